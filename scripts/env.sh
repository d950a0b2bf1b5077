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
# Network rule: DDS stays on this machine. With Fast DDS (the default RMW) the loopback profile binds
# every UDP socket to 127.0.0.1 and discovers peers there (docs/setup.md, Network); it is the discovery
# configuration, hence SYSTEM_DEFAULT. Any other RMW, or no profile: LOCALHOST.
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
_hsehv_dds="$_hsehv_top/src/hsehv_ros/config/fastdds_loopback.xml"
case "${RMW_IMPLEMENTATION:-rmw_fastrtps_cpp}" in
  rmw_fastrtps_cpp | rmw_fastrtps_dynamic_cpp)
    if [ -f "$_hsehv_dds" ]; then
      export FASTDDS_DEFAULT_PROFILES_FILE="$_hsehv_dds"  # Fast DDS 3 (Kilted)
      for _hsehv_p in ${AMENT_PREFIX_PATH//:/ }; do  # Fast DDS 2 (Jazzy) reads the older name
        if compgen -G "$_hsehv_p/lib/libfastrtps.so*" >/dev/null; then
          export FASTRTPS_DEFAULT_PROFILES_FILE="$_hsehv_dds"
        fi
      done
      export ROS_AUTOMATIC_DISCOVERY_RANGE=SYSTEM_DEFAULT
    fi
    ;;
esac
export ROS_LOG_DIR="${ROS_LOG_DIR:-$_hsehv_top/log/ros}"
export MPLBACKEND="${MPLBACKEND:-Agg}"
unset _hsehv_top _hsehv_u _hsehv_dds _hsehv_p
