#!/usr/bin/env bash
# Set up (idempotent), then run the test suite:  scripts/test.sh [PYTEST ARGS...]
# pytest exit code 5 (no tests collected) counts as a failure.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
bash "$ROOT/scripts/setup.sh"
cd "$ROOT"
rc=0
bash "$ROOT/scripts/run.sh" python -m pytest tests -q "$@" || rc=$?
if [[ "$rc" == 5 ]]; then
  echo "test.sh: pytest collected no tests (exit 5), treated as failure" >&2
fi
exit "$rc"
