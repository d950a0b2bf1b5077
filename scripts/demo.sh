#!/usr/bin/env bash
# The main job: the paper's KLK2 study end to end over the ROS graph (see src/hsehv_bringup).
set -eo pipefail
top=$(cd "$(dirname "$0")/.." && pwd)
cd "$top"
. scripts/env.sh
export ROS_DOMAIN_ID="${ROS_DOMAIN_ID:-$(( 100 + RANDOM % 100 ))}"
export ROS_LOG_DIR="$top/log/ros-demo"
exec scripts/in-netns.sh "$top/install/hsehv_bringup/lib/hsehv_bringup/study" --out "${OUT:-$top/out}" "$@"
