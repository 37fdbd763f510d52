#!/usr/bin/env bash
# Soak of the run loop in real time: a 640×480 approach sequence played in a loop at 90 fps for
# DURATION_S seconds (default 3600), with a fault injected every PERIOD_S seconds (default 6:
# freeze, stall, blank, constant depth, a backwards jump, an FSR at the rail, a lost heartbeat,
# in turn) and the system re-armed 3 s after each. Samples the process's RSS every 10 s and
# reports (scripts/bench/soak_report.py): RSS after warm-up and its slope, log records lost,
# latency p50/p99 per 5-minute window, and the time from each injection to the supervisor's
# fault.
#
#   scripts/bench/soak.sh [DURATION_S] [OUT_DIR]     e.g. scripts/bench/soak.sh 600 /tmp/soak
#   (PERIOD_S=N: a fault every N seconds; EXOGRASP=PATH: the binary to run)
set -euo pipefail
cd "$(dirname "$0")/../.."
duration=${1:-3600}
out=${2:-/tmp/exograsp-soak}
period=${PERIOD_S:-6}
mkdir -p "$out"
# EXOGRASP=PATH runs that binary instead of building one (e.g. a copy, so that rebuilding
# during an hour-long soak cannot touch the running file).
exe=${EXOGRASP:-}
if [ -z "$exe" ]; then
  cargo build --release -p exograsp 2>/dev/null
  exe=target/release/exograsp
fi
if [ ! -d "$out/frames/seq_000_banana" ]; then
  "$exe" sim approach --out "$out/frames" --seed 1 --objects banana --sequences 1 --overwrite >/dev/null
fi
seq_dir=$(ls -d "$out"/frames/seq_000_* | head -1)
kinds=(freeze stall blank constant back fsr heartbeat)
args=()
script="$out/rearm.csv"
: >"$script"
echo "0,arm" >>"$script"
n=0
for ((t = period; t < duration - period; t += period)); do
  k=${kinds[$((n % ${#kinds[@]}))]}
  case $k in
    fsr) args+=(--inject "fsr@$t+0.5=1023") ;;
    back) args+=(--inject "back@$t=10") ;;
    heartbeat) args+=(--inject "heartbeat@$t+1") ;;
    *) args+=(--inject "$k@$t+0.6") ;;
  esac
  echo "$((t + 3)),arm" >>"$script"
  n=$((n + 1))
done
log="$out/soak.jsonl"
rss="$out/rss.txt"
: >"$rss"
"$exe" run --source "dir:$seq_dir" --loop --fps 90 --mode vision --duration-s "$duration" \
  --script "$script" --log "$log" --overwrite --quiet "${args[@]}" 2>"$out/stderr.txt" &
pid=$!
start=$(date +%s)
while kill -0 "$pid" 2>/dev/null; do
  r=$(awk '/VmRSS/ {print $2}' "/proc/$pid/status" 2>/dev/null || true)
  [ -n "$r" ] && echo "$(($(date +%s) - start)) $r" >>"$rss"
  sleep 10
done
status=0
wait "$pid" || status=$?
echo "run exit status: $status (3 = the supervisor faulted, expected with injected faults)"
python3 scripts/bench/soak_report.py "$log" "$rss"
