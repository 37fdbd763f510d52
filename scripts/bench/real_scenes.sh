#!/usr/bin/env bash
# One-core speed of the detector on real depth frames, beside PCL supervoxels + LCCP
# (scripts/peers/lccp) on the same frames, and both accuracies on mOSD learn.
#
#   scripts/bench/real_scenes.sh [MOSD_DIR]
#
# Sets: fixtures/uois_lab_tabletop (640x480), fixtures/cleargrasp_real_d435 (1280x720) and, when
# given and present, MOSD_DIR (the 45 labelled mOSD learn frames, 640x480; not in the repository,
# see README "Data"). Builds release, pins every timed process to core 0 (`taskset -c 0`), runs
# `Detector::detect` REPEAT times per frame after WARMUP passes (crates/cli/examples/
# detect_timing.rs: every call a sample; median, p99 by nearest rank, max), then the LCCP peer
# once per frame (LCCP_REPEAT > 1: each frame's median of that many runs), and prints both side
# by side with the speed ratios. On MOSD_DIR it scores both with `exograsp eval accuracy`
# (the peer through `--predicted-labels`).
#
# Without PCL (pkg-config cannot find pcl_segmentation) the peer is skipped with a message and
# the detector's figures are still printed. Outputs (JSON reports, the peer's label images and
# timing.csv) go to OUT (default target/bench/real_scenes).
#
# Environment: REPEAT (20), WARMUP (2), LCCP_REPEAT (1), OUT, CORE (0), LCCP_FLAGS (extra peer
# options, e.g. "--extended-convexity --sanity-criterion").
set -euo pipefail

root="$(cd "$(dirname "$0")/../.." && pwd)"
cd "$root"
mosd="${1:-}"
repeat="${REPEAT:-20}"
warmup="${WARMUP:-2}"
lccp_repeat="${LCCP_REPEAT:-1}"
out="${OUT:-$root/target/bench/real_scenes}"
core="${CORE:-0}"
lccp_flags="${LCCP_FLAGS:-}"

pin=()
if command -v taskset >/dev/null 2>&1; then
  pin=(taskset -c "$core")
else
  echo "real_scenes: taskset not found: timings are NOT pinned to one core" >&2
fi

sets=("fixtures/uois_lab_tabletop" "fixtures/cleargrasp_real_d435")
names=("uois" "cleargrasp")
if [[ -n "$mosd" && -d "$mosd" ]]; then
  sets+=("$mosd")
  names+=("mosd")
elif [[ -n "$mosd" ]]; then
  echo "real_scenes: $mosd: no such directory; skipping the mOSD set" >&2
  mosd=""
else
  echo "real_scenes: no MOSD_DIR given; skipping the mOSD set (and the accuracy comparison)" >&2
fi

mkdir -p "$out"
echo "== build (release)" >&2
cargo build --release -q -p exograsp --bin exograsp --example detect_timing
exograsp="$root/target/release/exograsp"
timing="$root/target/release/examples/detect_timing"

echo "== uptime: $(uptime)"
echo "== detector: Detector::detect, default configuration, ${pin[*]:-unpinned}, repeat $repeat, warm-up $warmup"
OMP_NUM_THREADS=1 "${pin[@]}" "$timing" --repeat "$repeat" --warmup "$warmup" \
  --out "$out/detector.json" "${sets[@]}"

lccp_bin=""
if lccp_bin="$(scripts/peers/lccp/build.sh "$root/target/peers/lccp" 2>"$out/lccp_build.log" | tail -n 1)" \
   && [[ -x "$lccp_bin" ]]; then
  echo "== PCL supervoxels + LCCP ($lccp_bin), ${pin[*]:-unpinned}, repeat $lccp_repeat${lccp_flags:+, $lccp_flags}"
  for i in "${!sets[@]}"; do
    rm -rf "$out/lccp/${names[$i]}"
    # shellcheck disable=SC2086
    OMP_NUM_THREADS=1 "${pin[@]}" "$lccp_bin" --repeat "$lccp_repeat" $lccp_flags \
      --out "$out/lccp/${names[$i]}" "${sets[$i]}" 2>"$out/lccp_${names[$i]}.log"
  done
else
  echo "== PCL supervoxels + LCCP: SKIPPED, the peer did not build (PCL not installed?):" >&2
  sed 's/^/   /' "$out/lccp_build.log" >&2
  lccp_bin=""
fi

echo "== speed per frame, ms (ours: every call a sample; LCCP: one value per frame)"
python3 - "$out" "$lccp_bin" "${names[@]}" <<'EOF'
import csv, json, math, os, sys
out, lccp_bin, names = sys.argv[1], sys.argv[2], sys.argv[3:]
ours = json.load(open(os.path.join(out, "detector.json")))["sets"]
def rank(v, q):
    v = sorted(v)
    return v[max(1, min(len(v), math.ceil(q * len(v)))) - 1]
rows, summary = [], {"uptime": os.popen("uptime").read().strip(), "sets": []}
print(f"{'set':<11} {'size':>9} {'frames':>6} | {'ours med':>8} {'p99':>7} {'max':>7} | "
      f"{'LCCP med':>8} {'p99':>7} {'max':>7} | {'x med':>6} {'x p99':>6}")
for name, o in zip(names, ours):
    s = {"set": name, "dir": o["dir"], "frames": o["frames"],
         "ours": {k: o[k] for k in ("median_ms", "p99_ms", "max_ms", "samples")}}
    line = (f"{name:<11} {str(o['width'])+'x'+str(o['height']):>9} {o['frames']:>6} | "
            f"{o['median_ms']:>8.2f} {o['p99_ms']:>7.2f} {o['max_ms']:>7.2f} | ")
    t = os.path.join(out, "lccp", name, "timing.csv")
    if lccp_bin and os.path.isfile(t):
        ms = [float(r["total_ms"]) for r in csv.DictReader(open(t))]
        l = {"median_ms": rank(ms, 0.5), "p99_ms": rank(ms, 0.99), "max_ms": max(ms), "samples": len(ms)}
        s["lccp"] = l
        s["ratio_median"] = l["median_ms"] / o["median_ms"]
        s["ratio_p99"] = l["p99_ms"] / o["p99_ms"]
        line += (f"{l['median_ms']:>8.2f} {l['p99_ms']:>7.2f} {l['max_ms']:>7.2f} | "
                 f"{s['ratio_median']:>6.1f} {s['ratio_p99']:>6.1f}")
    else:
        line += f"{'-':>8} {'-':>7} {'-':>7} | {'-':>6} {'-':>6}"
    print(line)
    summary["sets"].append(s)
json.dump(summary, open(os.path.join(out, "speed.json"), "w"), indent=1)
EOF

if [[ -n "$mosd" ]]; then
  echo "== accuracy on $mosd (exograsp eval accuracy --labels mosd)"
  "$exograsp" eval accuracy --labels mosd "$mosd" --out "$out/accuracy_ours.json" --overwrite \
    --format json >/dev/null
  reports=("ours=$out/accuracy_ours.json")
  if [[ -n "$lccp_bin" ]]; then
    "$exograsp" eval accuracy --labels mosd "$mosd" --predicted-labels "$out/lccp/mosd" \
      --out "$out/accuracy_lccp.json" --overwrite --format json >/dev/null
    reports+=("LCCP=$out/accuracy_lccp.json")
  fi
  python3 - "${reports[@]}" <<'EOF'
import json, sys
print(f"{'method':<6} {'target accuracy':>16} {'instance recall':>16} {'plane IoU':>10} "
      f"{'merged':>7} {'over-seg':>9} {'median ms':>10}")
for arg in sys.argv[1:]:
    name, path = arg.split("=", 1)
    r = json.load(open(path))["runs"][0]["sets"][0]["report"]
    s, t = r["summary"], r["timing"]
    f = lambda x, d=3: "-" if x is None else f"{x:.{d}f}"
    print(f"{name:<6} {f(s['target_accuracy']):>8} ({s['target_correct']}/{s['frames_with_true_target']})"
          f" {f(s['instance_recall']):>8} ({s['objects_recalled']}/{s['objects_evaluated']})"
          f" {f(s['plane_iou_mean']):>10} {s['merged']:>7} {s['over_segmented']:>9}"
          f" {f(t['median_ms'], 1):>10}")
EOF
  echo "(accuracy runs are not pinned; their times are the eval's own, under the current load)"
fi
echo "== outputs in $out"
