#!/usr/bin/env bash
# Start sim_node, policy_node and learner_node with one parameter file; Ctrl-C (or SIGTERM) stops all
# three cleanly. Usage: scripts/bringup.sh [PARAMS_FILE] [--duration S]
#   PARAMS_FILE  default src/tbtl_bringup/config/tbtl.yaml
#   --duration S stop by itself after S seconds (for scripts and tests)
set -eo pipefail
. "$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)/setup.sh"
params="$TBTL_ROOT/src/tbtl_bringup/config/tbtl.yaml"
duration=""
while [ $# -gt 0 ]; do
  case "$1" in
    --duration) duration="$2"; shift 2;;
    -h|--help) sed -n '2,5p' "$0"; exit 0;;
    *) params="$1"; shift;;
  esac
done
[ -f "$params" ] || { echo "bringup: parameter file $params not found" >&2; exit 2; }
echo "[bringup] ROS_DOMAIN_ID=${ROS_DOMAIN_ID:-0} ROS_AUTOMATIC_DISCOVERY_RANGE=${ROS_AUTOMATIC_DISCOVERY_RANGE:-SUBNET} params $params"
. "$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)/children.sh"
stop() { echo "[bringup] stopping ${pids[*]}"; stop_children; }
trap 'stop; exit 0' INT TERM
sim_node --ros-args --params-file "$params" & pids+=($!)
policy_node --ros-args --params-file "$params" & pids+=($!)
learner_node --ros-args --params-file "$params" & pids+=($!)
if [ -n "$duration" ]; then
  sleep "$duration" & wait $! || true
  stop
else
  wait
fi
