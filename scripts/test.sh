#!/usr/bin/env bash
# Set up with the test extras (idempotent), lint, then run the test suite:
#
#   scripts/test.sh [PYTEST ARGS...]     e.g. -m "not ros" (the core alone, seconds), -m "not slow", -k NAME
#
# `ruff check` runs first (pyproject.toml holds its configuration) and its findings are printed; the tests
# run either way, and the script fails if ruff or pytest failed. ACLS_LINT=0 skips the lint.
# pytest exit code 5 (no tests collected) counts as a failure.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
bash "$ROOT/scripts/setup.sh" --test
cd "$ROOT"
lint=0
if [[ "${ACLS_LINT:-1}" != 0 ]]; then
  "$ROOT/.venv/bin/ruff" check . || {
    lint=1
    echo "test.sh: ruff check found problems (listed above); running the tests anyway" >&2
  }
fi
rc=0
bash "$ROOT/scripts/run.sh" python -m pytest tests -q "$@" || rc=$?
if [[ "$rc" == 5 ]]; then
  echo "test.sh: pytest collected no tests (exit 5), treated as failure" >&2
fi
if [[ "$rc" == 0 && "$lint" != 0 ]]; then
  echo "test.sh: tests passed, but ruff check failed" >&2
  rc=1
fi
exit "$rc"
