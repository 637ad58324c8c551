#!/usr/bin/env bash
# Set up with the test extras (idempotent), lint, then run the test suite:
#
#   scripts/test.sh [PYTEST ARGS...]     e.g. -m "not ros" (the core alone, seconds), -m "not slow", -k NAME
#
# `ruff check` and then mypy on the ROS-free cores run first (pyproject.toml holds their configuration) and
# their findings are printed; the tests run either way, and the script fails if ruff, mypy or pytest failed.
# ACLS_LINT=0 skips both. pytest prints the 15 slowest tests at the end (--durations=15), and
# pytest-timeout ends any test that runs past the timeout in pyproject.toml. The tests run on ACLS_TEST_WORKERS
# worker processes (pytest-xdist; default 2, CI's cores; 0 runs them in this one process): each test's graphs
# are on DDS domains leased for it alone, so tests on two workers never see each other.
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
  "$ROOT/.venv/bin/mypy" || {
    lint=1
    echo "test.sh: mypy found problems (listed above); running the tests anyway" >&2
  }
fi
rc=0
workers="${ACLS_TEST_WORKERS:-2}"
parallel=()
[[ "$workers" != 0 ]] && parallel=(-n "$workers")
bash "$ROOT/scripts/run.sh" python -m pytest tests -q --durations=15 "${parallel[@]}" "$@" || rc=$?
if [[ "$rc" == 5 ]]; then
  echo "test.sh: pytest collected no tests (exit 5), treated as failure" >&2
fi
if [[ "$rc" == 0 && "$lint" != 0 ]]; then
  echo "test.sh: tests passed, but ruff check or mypy failed" >&2
  rc=1
fi
exit "$rc"
