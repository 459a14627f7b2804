# Sourced by bringup.sh and ros_workers.sh: the processes they start (append PIDs to `pids`) and
# `stop_children`, which sends SIGINT to each, waits up to 30 s (a learner ends its current generation
# and writes its checkpoint first), asks a node still running for its threads' stacks (SIGUSR1: tbtl
# nodes print them to stderr), then SIGKILLs what is left. SIGINT is sent again every second: a node
# still starting (imports take seconds on a loaded machine) has no handler yet, and a background job of
# a script ignores SIGINT until the node installs one, so a single SIGINT could be lost (measured: the
# learner then ran on until the SIGKILL).
pids=()
stop_children() {
  trap - INT TERM
  for pid in "${pids[@]}"; do kill -INT "$pid" 2>/dev/null || true; done
  for pid in "${pids[@]}"; do
    for tick in $(seq 290); do
      kill -0 "$pid" 2>/dev/null || break
      if [ $((tick % 10)) -eq 0 ]; then kill -INT "$pid" 2>/dev/null || true; fi
      sleep 0.1
    done
    if kill -0 "$pid" 2>/dev/null; then kill -USR1 "$pid" 2>/dev/null || true; sleep 1; fi
    if kill -0 "$pid" 2>/dev/null; then
      echo "[children] $pid ($(ps -o args= -p "$pid" 2>/dev/null | cut -c1-120)) did not stop within 30 s: killed" >&2
      kill -KILL "$pid" 2>/dev/null || true
    fi
  done
  wait 2>/dev/null || true
}
