# Source this: the project's venv, the colcon workspace and loopback DDS.
# Usage: source ros2_ws/env.sh
_ws="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
_venv="${NEEDLE_VENV:-$(dirname "$_ws")/.venv}"
if [ ! -f "$_ws/install/setup.bash" ]; then
    echo "ros2_ws/env.sh: no workspace build; run: bash ros2_ws/setup.sh" >&2
    return 1
fi
export PATH="$_venv/bin:$PATH"
export VIRTUAL_ENV="$_venv"
export AMENT_PREFIX_PATH="$_venv${AMENT_PREFIX_PATH:+:$AMENT_PREFIX_PATH}"
# shellcheck disable=SC1091
source "$_ws/install/setup.bash"
# the wheels keep their shared libraries in the venv prefix; the generated setup does not add it
export LD_LIBRARY_PATH="$_venv/lib${LD_LIBRARY_PATH:+:$LD_LIBRARY_PATH}"
export RMW_IMPLEMENTATION="${RMW_IMPLEMENTATION:-rmw_fastrtps_cpp}"
# loopback only unless the user chose otherwise (a multi-computer rig sets SUBNET)
export ROS_AUTOMATIC_DISCOVERY_RANGE="${ROS_AUTOMATIC_DISCOVERY_RANGE:-LOCALHOST}"
unset _ws _venv
