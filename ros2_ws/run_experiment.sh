#!/usr/bin/env bash
# The main job: set everything up (setup.sh), then run an experiment of
# config/experiments/ headless against the sim plant and print its result.
# Usage: ros2_ws/run_experiment.sh [NAME] [run_experiment options]   (NAME defaults to table1)
# As root the graph runs in a private network namespace with only loopback.
set -eo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
bash "$here/setup.sh" >&2
# shellcheck disable=SC1091
source "$here/env.sh"
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
export ROS_DOMAIN_ID="${ROS_DOMAIN_ID:-42}"
[ $# -gt 0 ] || set -- table1
cmd=("$here/install/needle_experiments/lib/needle_experiments/run_experiment" "$@")
if [ "$(id -u)" = 0 ] && unshare -n true 2>/dev/null; then
    exec unshare -n sh -c 'ip link set lo up && exec "$@"' sh "${cmd[@]}"
fi
exec "${cmd[@]}"
