#!/usr/bin/env bash
# Run a command inside a private network namespace with only loopback (multicast on), so that DDS
# traffic cannot leave this machine. Falls back to running it directly (DDS still restricted to
# localhost by ROS_AUTOMATIC_DISCOVERY_RANGE) where namespaces are not allowed.
set -eo pipefail
if [ "${HSEHV_NETNS:-}" != 1 ] && command -v unshare >/dev/null 2>&1 && unshare --net true 2>/dev/null; then
  exec unshare --net env HSEHV_NETNS=1 bash -c 'ip link set lo up && ip link set lo multicast on && exec "$@"' _ "$@"
fi
[ "${HSEHV_NETNS:-}" = 1 ] || echo "[netns] no private network namespace here; DDS restricted to localhost" >&2
exec "$@"
