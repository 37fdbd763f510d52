#!/usr/bin/env bash
# Latency and cost of the distributed system on loopback (feature `zenoh`): a camera node
# playing the fixture .bag in a loop (640×480, RVL), the host's `exograsp run` (vision mode,
# default detector) and a glove node on `exograsp virtual-mcu`, three processes, scouting off.
#
# For each rate (10, 30, 90 fps) and shared memory on / off (`--no-shm`, `shm=off` on all
# three), for DURATION_S seconds (default 20) after a warm-up:
#   - frame → host → glove-node command latency, p50 / p99 (`node glove --latency`: the camera
#     node's publication time of the newest frame the host had, carried by every command
#     `EXGC`, against the glove node's clock when the command arrives; one sample per new frame);
#   - CPU time per published frame of each process (utime + stime from /proc/PID/stat over the
#     measured window);
#   - frames published, received by the host, overwritten before the host took them (busy),
#     and lost (published, never received).
# SOAK_S=600 adds the soak: 30 fps for that long, shared memory on, RSS of each process every
# 10 s; reports frames lost and the RSS after warm-up, at the end and its slope.
#
#   scripts/bench/zenoh_latency.sh [OUT_DIR]            (default /tmp/exograsp-zenoh-bench)
#   RATES="10 30" SHM="on" DURATION_S=30 SOAK_S=600 CODEC=raw EXOGRASP=target/release/exograsp …
#
# Builds `cargo build --release -p exograsp --features zenoh` unless EXOGRASP is given.
set -euo pipefail
cd "$(dirname "$0")/../.."
out=${1:-/tmp/exograsp-zenoh-bench}
rates=${RATES:-10 30 90}
shms=${SHM:-on off}
duration=${DURATION_S:-20}
warmup=${WARMUP_S:-3}
codec=${CODEC:-rvl}
soak=${SOAK_S:-0}
mkdir -p "$out"
exe=${EXOGRASP:-}
if [ -z "$exe" ]; then
  cargo build --release -p exograsp --features zenoh --quiet
  exe=target/release/exograsp
fi
bag=fixtures/recordings/uois_lab_tabletop_9frames.bag

free_port() { python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1",0)); print(s.getsockname()[1])'; }
# utime + stime of a process, clock ticks.
cpu_ticks() { awk '{print $14 + $15}' "/proc/$1/stat" 2>/dev/null || echo 0; }
rss_kb() { awk '/VmRSS/ {print $2}' "/proc/$1/status" 2>/dev/null || echo 0; }

pids=()
cleanup() { for p in "${pids[@]}"; do kill "$p" 2>/dev/null || true; done; }
trap cleanup EXIT

# One measurement: fps, shm (on/off), seconds, tag. Writes $out/$tag.json.
measure() {
  local fps=$1 shm=$2 secs=$3 tag=$4
  local d="$out/$tag"
  rm -rf "$d"
  mkdir -p "$d"
  local pc pg noshm="" q=""
  pc=$(free_port)
  pg=$(free_port)
  if [ "$shm" = off ]; then noshm=--no-shm; q="&shm=off"; fi
  # The board.
  "$exe" virtual-mcu --no-object >"$d/mcu.out" 2>"$d/mcu.err" &
  local mcu=$!
  pids+=("$mcu")
  for _ in $(seq 100); do [ -s "$d/mcu.out" ] && break; sleep 0.1; done
  local pty
  pty=$(head -1 "$d/mcu.out")
  "$exe" node glove --actuator "serial:$pty" --listen "tcp/127.0.0.1:$pg" --latency $noshm \
    >"$d/glove.out" 2>"$d/glove.err" &
  local glove=$!
  pids+=("$glove")
  "$exe" node camera --source "bag:$bag" --loop --fps "$fps" --listen "tcp/127.0.0.1:$pc" \
    --codec "$codec" --wait-subscriber --duration-s $((secs + warmup + 15)) $noshm >"$d/camera.out" 2>"$d/camera.err" &
  local cam=$!
  pids+=("$cam")
  "$exe" run --source "zenoh?connect=tcp/127.0.0.1:$pc&timeout_ms=30000$q" \
    --actuator "zenoh?connect=tcp/127.0.0.1:$pg&timeout_ms=30000$q" --mode vision \
    --duration-s $((secs + warmup + 60)) --quiet --log "$d/host.jsonl" >"$d/host.out" 2>"$d/host.err" &
  local host=$!
  pids+=("$host")
  echo "fps $fps, shm $shm, codec $codec: board $mcu, glove node $glove, camera node $cam, host $host" >&2
  # Wait for the stream, then the warm-up.
  for _ in $(seq 600); do grep -q '"type":"frame"' "$d/host.jsonl" 2>/dev/null && break; sleep 0.1; done
  sleep "$warmup"
  local c0 h0 g0 m0 t0
  c0=$(cpu_ticks $cam); h0=$(cpu_ticks $host); g0=$(cpu_ticks $glove); m0=$(cpu_ticks $mcu)
  t0=$(date +%s.%N)
  : >"$d/rss.txt"
  local left=$secs
  while [ "$left" -gt 0 ]; do
    local step=$((left < 10 ? left : 10))
    sleep "$step"
    left=$((left - step))
    echo "$(date +%s.%N) $(rss_kb $cam) $(rss_kb $host) $(rss_kb $glove)" >>"$d/rss.txt"
  done
  local c1 h1 g1 m1 t1
  c1=$(cpu_ticks $cam); h1=$(cpu_ticks $host); g1=$(cpu_ticks $glove); m1=$(cpu_ticks $mcu)
  t1=$(date +%s.%N)
  # The camera node ends by its --duration-s (no end-of-stream message: the host does not
  # stop); then the host and the glove node are stopped by SIGINT (their summaries).
  wait "$cam" || true
  kill -INT "$host" 2>/dev/null || true
  wait "$host" || true
  kill -INT "$glove" 2>/dev/null || true
  wait "$glove" || true
  kill "$mcu" 2>/dev/null || true
  wait "$mcu" 2>/dev/null || true
  python3 - "$d" "$fps" "$shm" "$t0" "$t1" "$c0" "$c1" "$h0" "$h1" "$g0" "$g1" "$m0" "$m1" \
    "$(getconf CLK_TCK)" >"$out/$tag.json" <<'EOF'
import json, re, sys
d, fps, shm = sys.argv[1], float(sys.argv[2]), sys.argv[3]
t0, t1, c0, c1, h0, h1, g0, g1, m0, m1, hz = map(float, sys.argv[4:15])
wall = t1 - t0
cam = json.loads(open(f"{d}/camera.out").read().strip().splitlines()[-1])
glove = json.loads(open(f"{d}/glove.out").read().strip().splitlines()[-1])
err = open(f"{d}/host.err").read()
m = re.search(r"(\d+) frame messages received, (\d+) overwritten", err)
received, overwritten = (int(m.group(1)), int(m.group(2))) if m else (None, None)
log = [json.loads(l) for l in open(f"{d}/host.jsonl")]
processed = sum(1 for r in log if r["type"] == "frame")
# The host is stopped by SIGINT at the end: its `signal` fault is not counted.
faults = [r["event"]["fault"] for r in log
          if r["type"] == "event" and r["event"]["event"] == "fault" and r["event"]["fault"] != "signal"]
frames_in_window = fps * wall
rss = [list(map(float, l.split())) for l in open(f"{d}/rss.txt")]
out = {
    "fps": fps, "shm": shm, "codec": cam["codec"], "window_s": round(wall, 1),
    "frames_published": cam["frames"], "late_frames": cam["late_frames"],
    "frames_received": received, "frames_overwritten": overwritten,
    "frames_lost": None if received is None else cam["frames"] - received,
    "frames_processed": processed,
    "frame_to_glove_node_ms": glove.get("frame_to_node_ms"),
    "cpu_ms_per_frame": {
        "camera": round((c1 - c0) / hz * 1e3 / frames_in_window, 3),
        "host": round((h1 - h0) / hz * 1e3 / frames_in_window, 3),
        "glove": round((g1 - g0) / hz * 1e3 / frames_in_window, 3),
        "board": round((m1 - m0) / hz * 1e3 / frames_in_window, 3),
    },
    "rss_kb": {"first": rss[0][1:] if rss else None, "last": rss[-1][1:] if rss else None,
               "order": ["camera", "host", "glove"]},
    "glove_commands": glove["commands"], "faults": faults,
}
if len(rss) >= 3:
    # Least-squares slope of each process's RSS, kB per minute.
    ts = [r[0] for r in rss]
    mt = sum(ts) / len(ts)
    slopes = []
    for k in (1, 2, 3):
        ys = [r[k] for r in rss]
        my = sum(ys) / len(ys)
        num = sum((t - mt) * (y - my) for t, y in zip(ts, ys))
        den = sum((t - mt) ** 2 for t in ts)
        slopes.append(round(num / den * 60, 1))
    out["rss_slope_kb_per_min"] = slopes
print(json.dumps(out))
EOF
  cat "$out/$tag.json"
}

echo "load: $(uptime)"
for shm in $shms; do
  for fps in $rates; do
    measure "$fps" "$shm" "$duration" "fps${fps}_shm_${shm}"
  done
done
if [ "$soak" -gt 0 ]; then
  measure 30 on "$soak" "soak_${soak}s"
fi
echo "load: $(uptime)"
