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
# Network rule (hard): DDS stays on this machine, ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST always
# (every datagram then goes to 127.0.0.1). With Fast DDS (the default RMW) the loopback profile also
# puts its own receive sockets on 127.0.0.1; rmw_fastrtps still adds, under LOCALHOST, a UDPv4
# transport of its own with one socket on 0.0.0.0 and one on each non-loopback address, which the
# profile cannot remove (docs/setup.md, Network).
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
    fi
    ;;
esac
export ROS_LOG_DIR="${ROS_LOG_DIR:-$_hsehv_top/log/ros}"
export MPLBACKEND="${MPLBACKEND:-Agg}"
unset _hsehv_top _hsehv_u _hsehv_dds _hsehv_p
