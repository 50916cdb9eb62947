#!/usr/bin/env bash
# Start one node of a package, ros2-run style, with the loopback DDS settings.
# Usage: ros2_ws/run_node.sh PKG EXE [PARAMS_FILE ...] [-- extra arguments of the executable]
#   The node reads only the files given (none: its built-in defaults). For a node
#   with its profile: ros2_ws/bringup.sh sim|rig [OVERRIDES.yaml] --nodes PKG
# Uses `ros2 run` on a real Jazzy install, else the colcon-installed executable
# ros2_ws/install/PKG/lib/PKG/EXE. The node replaces this shell (exec), so
# signals sent to this script's PID reach the node.
set -eo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
[ $# -ge 2 ] || { sed -n '2,9p' "$0" >&2; exit 2; }
pkg=$1 exe=$2; shift 2
ros_args=()
while [ $# -gt 0 ] && [ "$1" != "--" ]; do
    [ -f "$1" ] || { echo "run_node.sh: no parameters file $1" >&2; exit 2; }
    ros_args+=(--params-file "$1"); shift
done
[ "${1:-}" = "--" ] && shift
[ ${#ros_args[@]} -gt 0 ] && ros_args=(--ros-args "${ros_args[@]}")
# shellcheck disable=SC1091
source "$here/env.sh"
if command -v ros2 >/dev/null 2>&1; then
    exec ros2 run "$pkg" "$exe" "$@" "${ros_args[@]}"
fi
bin="$here/install/$pkg/lib/$pkg/$exe"
[ -x "$bin" ] || { echo "run_node.sh: no executable $bin (run ros2_ws/setup.sh)" >&2; exit 2; }
exec "$bin" "$@" "${ros_args[@]}"
