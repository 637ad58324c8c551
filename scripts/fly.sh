#!/usr/bin/env bash
# Set up (idempotent), then fly the paper landing through the ROS 2 node graph:  scripts/fly.sh [LAUNCHER ARGS...]
# (python -m acls_bringup.launcher --help lists the options: scenario, controller, one process, real time, ...)
# Relative paths given (--scenario my.yaml, --runs-dir, --config-dir) are the caller's, resolved against the
# directory it was run from; run directories go to the repository's runs/ unless --runs-dir says otherwise.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
bash "$ROOT/scripts/setup.sh"
runs=("--runs-dir" "$ROOT/runs")
for arg in "$@"; do
    [[ $arg == --runs-dir || $arg == --runs-dir=* ]] && runs=()
done
# the launcher runs in the caller's directory: its relative paths mean what the caller meant
exec bash "$ROOT/scripts/run.sh" python -m acls_bringup.launcher "${runs[@]}" "$@"
