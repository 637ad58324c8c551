# shellcheck shell=bash
# Source me:  source scripts/env.sh
# Activates .venv, puts the venv prefix on AMENT_PREFIX_PATH (the ROS 2 wheels
# live there; get_package_share_directory needs it) and overlays ros2_ws/install.
# Run scripts/setup.sh first. Safe under `set -u` (relaxed only while
# sourcing the venv/colcon scripts).

_acls_root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
if [[ ! -x "$_acls_root/.venv/bin/python" || ! -f "$_acls_root/ros2_ws/install/local_setup.bash" ]]; then
  echo "env.sh: not set up yet, run $_acls_root/scripts/setup.sh" >&2
  unset _acls_root
  return 1 2>/dev/null || exit 1
fi

case $- in *u*) _acls_had_u=1; set +u ;; *) _acls_had_u=0 ;; esac

# shellcheck disable=SC1091
source "$_acls_root/.venv/bin/activate"
# the venv prefix, unless a sourced ROS 2 install provides the ament index
case ":${AMENT_PREFIX_PATH:-}:" in
  *":$VIRTUAL_ENV:"*) ;;
  *) export AMENT_PREFIX_PATH="${AMENT_PREFIX_PATH:+$AMENT_PREFIX_PATH:}$VIRTUAL_ENV" ;;
esac
case ":${CMAKE_PREFIX_PATH:-}:" in
  *":$VIRTUAL_ENV:"*) ;;
  *) export CMAKE_PREFIX_PATH="${CMAKE_PREFIX_PATH:+$CMAKE_PREFIX_PATH:}$VIRTUAL_ENV" ;;
esac
# the workspace overlay (every package of src/)
COLCON_CURRENT_PREFIX="$_acls_root/ros2_ws/install"
# shellcheck disable=SC1091
source "$_acls_root/ros2_ws/install/local_setup.bash"
unset COLCON_CURRENT_PREFIX

export PYTHONUNBUFFERED=1
# The matrices are small: BLAS worker threads only add scheduling jitter to each
# control step (p99 of an 11x11 expm went from 40 us to 8 ms with them).
export OPENBLAS_NUM_THREADS="${OPENBLAS_NUM_THREADS:-1}" OMP_NUM_THREADS="${OMP_NUM_THREADS:-1}"
export ACLS_ROOT="$_acls_root"

[[ "$_acls_had_u" == 1 ]] && set -u
unset _acls_root _acls_had_u
return 0 2>/dev/null || true
