# Sourced by bringup.sh and ros_workers.sh: the processes they start (append PIDs to `pids`) and
# `stop_children`, which sends SIGINT to each, waits up to 30 s in all (one deadline for every process: a
# learner ends its current generation and writes its checkpoint first), asks a node still running for its
# threads' stacks (SIGUSR1: tbtl nodes print them to stderr), then SIGKILLs what is left. SIGINT is sent again
# every second: a node still starting (imports take seconds on a loaded machine) has no handler yet, and a
# background job of a script ignores SIGINT until the node installs one, so a single SIGINT could be lost
# (measured: the learner then ran on until the SIGKILL). It says how long the stop took, so that a log shows
# whether a slow stop was this wait.
pids=()
stop_children() {
  trap - INT TERM
  local began=$SECONDS
  for pid in "${pids[@]}"; do kill -INT "$pid" 2>/dev/null || true; done
  local tick=0
  for pid in "${pids[@]}"; do
    while [ "$tick" -lt 290 ] && kill -0 "$pid" 2>/dev/null; do
      tick=$((tick + 1))
      if [ $((tick % 10)) -eq 0 ]; then
        for other in "${pids[@]}"; do kill -INT "$other" 2>/dev/null || true; done
      fi
      sleep 0.1
    done
  done
  local left=()
  for pid in "${pids[@]}"; do
    if kill -0 "$pid" 2>/dev/null; then left+=("$pid"); fi
  done
  if [ ${#left[@]} -gt 0 ]; then
    for pid in "${left[@]}"; do kill -USR1 "$pid" 2>/dev/null || true; done
    sleep 1  # the stacks they were asked for
    for pid in "${left[@]}"; do
      echo "[children] $pid ($(ps -o args= -p "$pid" 2>/dev/null | cut -c1-120)) did not stop within 30 s: killed" >&2
      kill -KILL "$pid" 2>/dev/null || true
    done
  fi
  wait 2>/dev/null || true
  echo "[children] stopped in $((SECONDS - began)) s" >&2
}
