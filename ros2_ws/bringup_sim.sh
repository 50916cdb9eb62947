#!/usr/bin/env bash
# Start the whole graph against the simulated plant, node by node, each a
# separate process ros2-run style (run_node.sh), all on loopback DDS.
# Ctrl-C (or SIGTERM to this script) stops every node.
# Usage: ros2_ws/bringup_sim.sh [PARAMS_DIR]
#   PARAMS_DIR holds PKG.yaml per node (default: config/); the experiment
#   runner passes a folder of per-trial files.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
params="${1:-$(dirname "$here")/config}"
export ROS_AUTOMATIC_DISCOVERY_RANGE="${ROS_AUTOMATIC_DISCOVERY_RANGE:-LOCALHOST}"
pids=()
stop_all() {
    trap - INT TERM EXIT
    for pid in "${pids[@]}"; do kill -INT "$pid" 2>/dev/null || true; done
    for pid in "${pids[@]}"; do wait "$pid" 2>/dev/null || true; done
}
trap stop_all INT TERM EXIT
start() {  # PKG EXE
    "$here/run_node.sh" "$1" "$2" "$params/$1.yaml" &
    pids+=($!)
    echo "bringup_sim: started $1/$2 (pid $!)"
}
start sim_plant sim_plant_node      # first: it hosts the CAN server the driver connects to
sleep 1
start robot_driver driver_node
start needle_estimator estimator_node
start needle_controller controller_node
echo "bringup_sim: graph up on ROS_DOMAIN_ID=${ROS_DOMAIN_ID:-0}; Ctrl-C stops it"
# a node that dies takes the graph down: a half graph must not keep running
wait -n "${pids[@]}" || true
echo "bringup_sim: a node exited; stopping the graph" >&2
