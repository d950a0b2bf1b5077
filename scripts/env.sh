# Source me: the environment every hsehv command runs in (venv or full ROS 2 install, the built
# workspace, DDS on loopback, logs inside the workspace). Safe to source more than once.
_hsehv_top=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
if [ -z "${ROS_DISTRO:-}" ] && [ -x "$_hsehv_top/.venv/bin/python" ]; then
  export VIRTUAL_ENV="$_hsehv_top/.venv"
  case ":$PATH:" in *":$VIRTUAL_ENV/bin:"*) ;; *) export PATH="$VIRTUAL_ENV/bin:$PATH" ;; esac
  export AMENT_PREFIX_PATH="$VIRTUAL_ENV${AMENT_PREFIX_PATH:+:$AMENT_PREFIX_PATH}"
  export CMAKE_PREFIX_PATH="$VIRTUAL_ENV${CMAKE_PREFIX_PATH:+:$CMAKE_PREFIX_PATH}"
fi
if [ -f "$_hsehv_top/install/setup.bash" ]; then
  # install/setup.bash is not safe under `set -u`.
  _hsehv_u=$-; set +u
  # shellcheck disable=SC1091
  . "$_hsehv_top/install/setup.bash"
  case $_hsehv_u in *u*) set -u ;; esac
fi
# Network rule: DDS discovery stays on this machine.
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
export ROS_LOG_DIR="${ROS_LOG_DIR:-$_hsehv_top/log/ros}"
export MPLBACKEND="${MPLBACKEND:-Agg}"
unset _hsehv_top _hsehv_u
