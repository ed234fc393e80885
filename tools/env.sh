# Source this file (bash) to get the package's environment: ROS (Noetic or Debian's), the catkin
# devel space in .ws, and .venv/bin first on PATH so every `#!/usr/bin/env python3` script
# (ours, rostest's hztest, ...) runs the interpreter that has both rospy and torch.
#   source tools/env.sh
# ROS' setup scripts read unset variables: relax `set -u` while sourcing them.
case $- in *u*) _sap_nounset=1; set +u ;; *) _sap_nounset=0 ;; esac
_sap_root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
if [ ! -f "$_sap_root/.ws/devel/setup.bash" ]; then
  echo "[env] .ws is not built yet: run 'make setup' first" >&2
  [ "$_sap_nounset" = 1 ] && set -u
  return 1 2>/dev/null || exit 1
fi
_sap_ros_setup="$(cat "$_sap_root/.stamps/ros_setup" 2>/dev/null)"
# shellcheck disable=SC1090
[ -n "$_sap_ros_setup" ] && source "$_sap_ros_setup"
# shellcheck disable=SC1091
source "$_sap_root/.ws/devel/setup.bash"
export PATH="$_sap_root/.venv/bin:$PATH"
export VIRTUAL_ENV="$_sap_root/.venv"
export PYTHONNOUSERSITE=1
# Logs of nodes and tests stay inside the build tree, not in ~/.ros.
export ROS_LOG_DIR="${ROS_LOG_DIR:-$_sap_root/.ws/log}"
[ "$_sap_nounset" = 1 ] && set -u
unset _sap_root _sap_ros_setup _sap_nounset
