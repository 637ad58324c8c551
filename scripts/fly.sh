#!/usr/bin/env bash
# Set up (idempotent), then fly the paper landing through the ROS 2 node graph:  scripts/fly.sh [LAUNCHER ARGS...]
# (python -m acls_control.launcher --help lists the options: scenario, controller, one process, real time, ...)
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
bash "$ROOT/scripts/setup.sh"
cd "$ROOT"
exec bash "$ROOT/scripts/run.sh" python -m acls_control.launcher "$@"
