#!/usr/bin/env bash
# Set up (idempotent), then fly the landing reproduction:  scripts/fly.sh [ARGS...]
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
bash "$ROOT/scripts/setup.sh"
cd "$ROOT"
exec bash "$ROOT/scripts/run.sh" python -m acls_control.reproduce "$@"
