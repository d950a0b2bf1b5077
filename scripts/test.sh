#!/usr/bin/env bash
# The whole test suite (library and ROS integration), DDS on loopback in a private namespace.
set -eo pipefail
top=$(cd "$(dirname "$0")/.." && pwd)
cd "$top"
. scripts/env.sh
export ROS_DOMAIN_ID="${ROS_DOMAIN_ID:-$(( 100 + RANDOM % 100 ))}"
export HSEHV_TEST_DOMAIN="$ROS_DOMAIN_ID"
export ROS_LOG_DIR="$top/log/ros-test"
set +e
scripts/in-netns.sh python -m pytest "$@"
rc=$?
set -e
if [ "$rc" = 5 ]; then
  echo "[test] no test ran: failing" >&2
  exit 1
fi
exit "$rc"
