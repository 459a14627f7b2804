#!/usr/bin/env bash
# Start N sim_node + policy_node pairs in the namespaces /w0 .. /w(N-1) (each pair with its own
# /wK/clock), for the learner's ros evaluator (learner_node parameter ros_workers: [/w0, /w1, ...]).
# Ctrl-C (or SIGTERM) stops them all. Start pairs on several machines of one DDS domain with
# --first K so that their namespaces do not clash.
# Nodes run with their defaults (lockstep sim) but two: the policy answers each state on arrival
# (lockstep:=true) on the wall clock, with no /clock to read, and the sim sends episode feedback once
# per simulated second (feedback_every:=120), as the learner's evaluator reads only results: a pair
# then uses fewer cores beside its lockstep chain (docs/journal.md, "the ROS pairs' cores"). --params FILE adds a
# parameter file, whose keys must match any namespace (/**/sim_node:, /**/policy_node:) and win.
# Usage: scripts/ros_workers.sh N [--first K] [--params FILE] [--duration S]
set -eo pipefail
. "$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)/setup.sh"
count="${1:-}"
[[ "$count" =~ ^[1-9][0-9]*$ ]] || { sed -n '2,11p' "$0"; exit 2; }
shift
first=0
params=()
duration=""
while [ $# -gt 0 ]; do
  case "$1" in
    --first) first="$2"; shift 2;;
    --params) params=(--params-file "$2"); shift 2;;
    --duration) duration="$2"; shift 2;;
    *) echo "ros_workers: unknown argument $1" >&2; exit 2;;
  esac
done
. "$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)/children.sh"
stop() { stop_children; }
trap 'stop; exit 0' INT TERM
for ((k = first; k < first + count; k++)); do
  ns="/w$k"
  sim_node --ros-args -r __ns:="$ns" -r /clock:="$ns/clock" -p feedback_every:=120 "${params[@]}" & pids+=($!)
  policy_node --ros-args -r __ns:="$ns" -r /clock:="$ns/clock" -p lockstep:=true "${params[@]}" & pids+=($!)
  echo "[ros_workers] $ns: sim_node ${pids[-2]}, policy_node ${pids[-1]}"
done
if [ -n "$duration" ]; then
  sleep "$duration" & wait $! || true
  stop
else
  wait
fi
