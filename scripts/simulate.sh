#!/usr/bin/env bash
# Runs N docking cycles (default 3) in the headless simulation and exits with roslaunch's exit
# code, or 1 when roslaunch reports that a required node exited with a non-zero code. roslaunch
# starts its own ROS master on a free port, so two runs do not collide.
#   bash scripts/simulate.sh [N] [extra roslaunch args, e.g. guidance:=3a]
set -euo pipefail

REPO="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
CYCLES="${1:-3}"
[ "$#" -gt 0 ] && shift
case "$CYCLES" in
  ''|*[!0-9]*) echo "usage: bash scripts/simulate.sh [N cycles] [roslaunch args...]" >&2; exit 2 ;;
esac

bash "$REPO/scripts/setup.sh"
# shellcheck disable=SC1091
source "$REPO/scripts/env.sh"

PORT="$(/usr/bin/python3 -c 'import socket; s = socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])')"
export ROS_MASTER_URI="http://127.0.0.1:$PORT"
export ROS_HOSTNAME=127.0.0.1
echo "simulate: $CYCLES cycle(s), ROS master on port $PORT, logs in $ROS_LOG_DIR"
LOG="$ROS_LOG_DIR/simulate-$(date +%Y%m%d-%H%M%S)-$$.log"
RESULTS="${LOG%.log}.json"
echo "simulate: full roslaunch output in $LOG"
set +e
# Show the test loop's per-cycle lines (and any error) as they come; everything goes to the log.
roslaunch -p "$PORT" leela_docking leela_docking_simulation.launch \
  headless:=true cycles:="$CYCLES" results_file:="$RESULTS" "$@" 2>&1 | tee "$LOG" \
  | grep --line-buffered -E '^(cycle |RESULT )|\[(FATAL|ERROR)\]'
rc=${PIPESTATUS[0]}
set -e
# roslaunch itself exits 0 when a required node ends, whatever that node's exit code: take the
# code it reports for the required node, so a failed simulation fails this script too.
if [ "$rc" -eq 0 ]; then
  node_rc="$(sed 's/\x1b\[[0-9;]*m//g' "$LOG" | grep -A1 'REQUIRED process' \
    | sed -n 's/.*process has died \[pid [0-9]*, exit code \(-\?[0-9]*\).*/\1/p' | head -n1)"
  if [ -n "$node_rc" ] && [ "$node_rc" != 0 ]; then
    echo "simulate: a required node exited with code $node_rc"
    rc=1
  fi
fi
if [ ! -s "$RESULTS" ]; then
  echo "simulate: no results were written (see $LOG)"
  exit 1
fi
echo "simulate: per-cycle results in $RESULTS"
# A top-down picture of the docking paths next to it (informative: a plotting problem is said,
# not fatal).
PYTHONPATH="$REPO/src${PYTHONPATH:+:$PYTHONPATH}" MPLBACKEND=Agg "$REPO/.venv/bin/python3" \
  -m leela_docking.analysis.trajectories "$RESULTS" --out "${RESULTS%.json}.png" \
  | sed 's/^/simulate: /' || echo "simulate: could not plot the trajectories"
# The summary is the very last line.
/usr/bin/python3 -c 'import json, sys; print(json.load(open(sys.argv[1]))["summary"])' "$RESULTS"
exit "$rc"
