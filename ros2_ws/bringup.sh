#!/usr/bin/env bash
# Start the whole graph with a profile: sim (against the simulated plant) or rig
# (socketcan can0, the rig's safety timing), from any directory, on loopback DDS
# unless ROS_AUTOMATIC_DISCOVERY_RANGE says otherwise. Ctrl-C stops every node.
# Usage: ros2_ws/bringup.sh sim|rig [OVERRIDES.yaml ...] [--nodes PKG,...] [--domain N]
#   Each node reads the installed profile, then the override files that have a
#   section for it, in that order. Runs the installed `bringup` of needle_bringup
#   (on a real Jazzy install: ros2 run needle_bringup bringup sim|rig ...).
set -eo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
[ $# -ge 1 ] || { sed -n '2,8p' "$0" >&2; exit 2; }
# shellcheck disable=SC1091
source "$here/env.sh"
exec "$here/install/needle_bringup/lib/needle_bringup/bringup" "$@"
