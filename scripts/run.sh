#!/usr/bin/env bash
# Run a command in the project environment:  scripts/run.sh CMD [ARGS...]
# (does not run setup.sh; see scripts/setup.sh)
set -euo pipefail
[[ $# -ge 1 ]] || { echo "usage: $0 CMD [ARGS...]" >&2; exit 2; }
# shellcheck disable=SC1091
source "$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)/env.sh"
exec "$@"
