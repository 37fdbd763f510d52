#!/usr/bin/env bash
# The cross-dataset table: the detector (and PCL supervoxels + LCCP, scripts/peers/lccp, as a
# peer) on every real source, one row per source.
#
#   scripts/eval/real.sh [OUT_DIR]
#
# Rows and what is scored on each:
# - mOSD learn, development / validation (scripts/eval/mosd_split.toml; the frames are not in
#   the repository: MOSD, default ../shared/data/labelled/mosd_learn): per-pixel table and object
#   labels, so target accuracy, instance recall, plane IoU (min over the frames), merged objects
#   (objects in a cluster that covers two or more), over-segmented objects (covered by two or more
#   clusters), by `exograsp eval accuracy --labels mosd` (crates/eval/README.md).
# - ClearGrasp (fixtures/cleargrasp_real_d435, RealSense D435, 1280x720): no instance labels.
#   Scored: whether the plane is the table (its normal points up towards the camera, n_y < -0.6,
#   |n_x| < 0.2, as crates/core/tests/real_planes.rs; the wall behind has n_x ~ 0.97).
# - UOIS (fixtures/uois_lab_tabletop), ARC 2017, TUM, PCL tutorials (REAL, default
#   ../shared/data/real): no labels of any kind; only the status, the time and the cluster count
#   are given. Their planes and objects were checked by eye (docs/images/README.md).
# The time column is `Detector::detect` on one core (`taskset -c CORE`), the median of every call
# (crates/cli/examples/detect_timing.rs, REPEAT calls per frame after WARMUP passes); LCCP's is
# the median over frames of its per-frame median of LCCP_REPEAT runs, on the same core, in the
# same run. Without PCL (pkg-config cannot find pcl_segmentation) the LCCP rows are skipped with
# a message.
#
# Environment: MOSD, REAL, REPEAT (10), WARMUP (1), LCCP (1; 0 skips the peer), LCCP_REPEAT (1),
# CORE (0), SET (extra `--set KEY=VALUE` arguments for the detector, space-separated, e.g.
# SET="separation.enabled=false"). Outputs (JSON reports, the peer's labels) in OUT_DIR
# (default target/eval/real).
set -euo pipefail

root="$(cd "$(dirname "$0")/../.." && pwd)"
cd "$root"
out="${1:-$root/target/eval/real}"
mosd="${MOSD:-$root/../shared/data/labelled/mosd_learn}"
real="${REAL:-$root/../shared/data/real}"
repeat="${REPEAT:-10}"
warmup="${WARMUP:-1}"
lccp="${LCCP:-1}"
lccp_repeat="${LCCP_REPEAT:-1}"
core="${CORE:-0}"
split="$root/scripts/eval/mosd_split.toml"
sets_args=()
for kv in ${SET:-}; do sets_args+=(--set "$kv"); done

pin=()
if command -v taskset >/dev/null 2>&1; then
  pin=(taskset -c "$core")
else
  echo "real.sh: taskset not found: timings are NOT pinned to one core" >&2
fi

mkdir -p "$out"
echo "== build (release)" >&2
cargo build --release -q -p exograsp --bin exograsp --example detect_timing
exograsp="$root/target/release/exograsp"
timing="$root/target/release/examples/detect_timing"

# Source folders: name, path, labels (mosd / none).
names=() dirs=() labelled=()
add() { names+=("$1"); dirs+=("$2"); labelled+=("$3"); }
if [[ -d "$mosd" ]]; then
  # The two halves as folders of links (depth, label, colour, intrinsics).
  python3 - "$split" "$mosd" "$out" <<'EOF'
import os, sys, tomllib
split, mosd, out = sys.argv[1:]
scenes = tomllib.load(open(split, "rb"))["scene"]
have = sorted(f[:-len("_depth.png")] for f in os.listdir(mosd) if f.endswith("_depth.png"))
listed = [f for s in scenes for f in s["frames"]]
dupes = sorted({f for f in listed if listed.count(f) > 1})
if dupes:
    sys.exit(f"real.sh: {split}: frames in more than one scene: {dupes}")
if sorted(listed) != have:
    sys.exit(f"real.sh: {split} lists {len(listed)} frames, {mosd} has {len(have)}: "
             f"missing from the split {sorted(set(have) - set(listed))}, "
             f"not in the folder {sorted(set(listed) - set(have))}")
for half, short in (("development", "dev"), ("validation", "val")):
    d = os.path.join(out, f"mosd_{short}")
    os.makedirs(d, exist_ok=True)
    for f in os.listdir(d):
        os.unlink(os.path.join(d, f))
    os.symlink(os.path.join(mosd, "intrinsics.json"), os.path.join(d, "intrinsics.json"))
    for s in scenes:
        if s["split"] not in ("development", "validation"):
            sys.exit(f"real.sh: {split}: scene {s['name']}: split must be development or validation")
        if s["split"] != half:
            continue
        for f in s["frames"]:
            for suffix in ("_depth.png", "_label.png", "_color.jpg"):
                src = os.path.join(mosd, f + suffix)
                if os.path.exists(src):
                    os.symlink(src, os.path.join(d, f + suffix))
EOF
  add "mOSD dev" "$out/mosd_dev" mosd
  add "mOSD val" "$out/mosd_val" mosd
else
  echo "real.sh: $mosd: no such directory; the mOSD rows are skipped" >&2
fi
add "ClearGrasp" "fixtures/cleargrasp_real_d435" planes
add "UOIS" "fixtures/uois_lab_tabletop" none
for s in arc2017_mit_princeton:ARC tum_rgbd_open3d:TUM pcl_tutorials:PCL; do
  if [[ -d "$real/${s%%:*}" ]]; then
    add "${s##*:}" "$real/${s%%:*}" none
  else
    echo "real.sh: $real/${s%%:*}: no such directory; the ${s##*:} row is skipped" >&2
  fi
done

echo "== uptime: $(uptime)"
echo "== detector timing: ${pin[*]:-unpinned}, repeat $repeat, warm-up $warmup ${SET:+(--set $SET)}"
OMP_NUM_THREADS=1 "${pin[@]}" "$timing" --repeat "$repeat" --warmup "$warmup" \
  "${sets_args[@]}" --out "$out/timing.json" "${dirs[@]}"

for i in "${!names[@]}"; do
  key="$(echo "${names[$i]}" | tr ' A-Z' '_a-z')"
  if [[ "${labelled[$i]}" == mosd ]]; then
    "$exograsp" eval accuracy --labels mosd "${dirs[$i]}" "${sets_args[@]}" \
      --out "$out/$key.accuracy.json" --overwrite --format json >/dev/null
  fi
  # Every frame's detection (status, plane, clusters).
  "$exograsp" detect "${sets_args[@]}" "${dirs[$i]}" >"$out/$key.detect.jsonl" || true
done

lccp_bin=""
if [[ "$lccp" == 1 ]]; then
  if lccp_bin="$(scripts/peers/lccp/build.sh "$root/target/peers/lccp" 2>"$out/lccp_build.log" | tail -n 1)" \
     && [[ -x "$lccp_bin" ]]; then
    echo "== PCL supervoxels + LCCP ($lccp_bin), ${pin[*]:-unpinned}, repeat $lccp_repeat"
    for i in "${!names[@]}"; do
      key="$(echo "${names[$i]}" | tr ' A-Z' '_a-z')"
      rm -rf "$out/lccp/$key"
      OMP_NUM_THREADS=1 "${pin[@]}" "$lccp_bin" --repeat "$lccp_repeat" \
        --out "$out/lccp/$key" "${dirs[$i]}" 2>"$out/lccp_$key.log"
      if [[ "${labelled[$i]}" == mosd ]]; then
        "$exograsp" eval accuracy --labels mosd "${dirs[$i]}" --predicted-labels "$out/lccp/$key" \
          --out "$out/$key.lccp.accuracy.json" --overwrite --format json >/dev/null
      fi
    done
  else
    echo "== PCL supervoxels + LCCP: SKIPPED, the peer did not build (PCL not installed?):" >&2
    sed 's/^/   /' "$out/lccp_build.log" >&2
    lccp_bin=""
  fi
fi

python3 - "$out" "$lccp_bin" "${#names[@]}" "${names[@]}" "${labelled[@]}" <<'EOF'
import csv, json, os, statistics, sys
out, lccp_bin, n = sys.argv[1], sys.argv[2], int(sys.argv[3])
names, labelled = sys.argv[4:4 + n], sys.argv[4 + n:4 + 2 * n]
timing = json.load(open(os.path.join(out, "timing.json")))["sets"]
key = lambda name: name.replace(" ", "_").lower()
f3 = lambda x: "–" if x is None else f"{x:.3f}"

def is_table(normal):
    return normal[1] < -0.6 and abs(normal[0]) < 0.2

rows, summary = [], []
for name, lab, t in zip(names, labelled, timing):
    k = key(name)
    dets = [json.loads(l) for l in open(os.path.join(out, f"{k}.detect.jsonl")) if l.strip()]
    ok = sum(d["status"] == "ok" for d in dets)
    clusters = statistics.median([sum(c["points"] >= 30 for c in d["clusters"]) for d in dets])
    res = {"source": name, "frames": len(dets), "size": f"{t['width']}x{t['height']}",
           "median_ms": t["median_ms"], "p99_ms": t["p99_ms"], "status_ok": ok,
           "median_clusters_30": clusters}
    methods = [("detector", f"{k}.accuracy.json", t["median_ms"])]
    lt = os.path.join(out, "lccp", k, "timing.csv")
    lccp_ms = None
    if lccp_bin and os.path.isfile(lt):
        v = sorted(float(r["total_ms"]) for r in csv.DictReader(open(lt)))
        lccp_ms = v[(len(v) - 1) // 2]
        res["lccp_median_ms"] = lccp_ms
        methods.append(("LCCP", f"{k}.lccp.accuracy.json", lccp_ms))
    for method, acc, ms in methods:
        row = [name, method]
        if lab == "mosd":
            s = json.load(open(os.path.join(out, acc)))["runs"][0]["sets"][0]["report"]["summary"]
            row += [f"{f3(s['target_accuracy'])} ({s['target_correct']}/{s['frames_with_true_target']})",
                    f"{f3(s['instance_recall'])} ({s['objects_recalled']}/{s['objects_evaluated']})",
                    f3(s["plane_iou_min"]), str(s["merged"]), str(s["over_segmented"])]
            res[method] = s
        elif lab == "planes" and method == "detector":
            tables = sum(d["plane"] is not None and is_table(d["plane"]["normal"]) for d in dets)
            row += ["not scored", "not scored", f"plane = table {tables}/{len(dets)}", "–", "–"]
            res["plane_is_table"] = tables
        else:
            row += ["not scored"] * 2 + ["–"] * 3
        row.append(f"{ms:.2f}")
        rows.append(row)
    summary.append(res)

head = ["source", "method", "target accuracy", "instance recall", "plane IoU min", "merged",
        "over-segmented", "median ms"]
print("| " + " | ".join(head) + " |")
print("|" + "---|" * len(head))
for r in rows:
    print("| " + " | ".join(r) + " |")
print()
for res in summary:
    line = (f"{res['source']}: {res['frames']} frames {res['size']}, status ok {res['status_ok']}/"
            f"{res['frames']}, median clusters of >= 30 points {res['median_clusters_30']}, "
            f"detector median {res['median_ms']:.2f} ms, p99 {res['p99_ms']:.2f} ms")
    if "lccp_median_ms" in res:
        line += f", LCCP median {res['lccp_median_ms']:.1f} ms ({res['lccp_median_ms'] / res['median_ms']:.1f}x)"
    print(line)
json.dump(summary, open(os.path.join(out, "summary.json"), "w"), indent=1)
EOF
echo "(not scored: the source has no instance labels; plane IoU needs table labels; times on one core)"
echo "== outputs in $out"
