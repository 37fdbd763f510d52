#!/usr/bin/env bash
# Whole-protocol approach sets rendered from every labelled real capture (`exograsp sim approach
# --from-real`), for `exograsp eval grasp`, split once by scene into development and validation.
#
#   scripts/eval/real_grasp_sets.sh [OUT_DIR]          (default target/eval/real_grasp)
#   exograsp eval grasp OUT_DIR/dev/* $(cat OUT_DIR/eval_args)   (tune on these only)
#   exograsp eval grasp OUT_DIR/val/* $(cat OUT_DIR/eval_args)   (the held-out figure)
#
# OUT_DIR/eval_args holds the detector setting the resolution needs: at WIDTHxHEIGHT below
# 640x480 the decimation is scaled so that the detector sees the point grid it sees at 640x480
# (`--set cloud.decimation=3` at 320x240).
#
# Sources (the capture folders are symlinks under OUT_DIR/captures; nothing is copied into the
# repository, and the mOSD frames never are — their licence forbids it):
# - mOSD learn (MOSD, default ../shared/data/labelled/mosd_learn): per-pixel table and object
#   labels (`--labels mosd`); split by scene as scripts/eval/mosd_split.toml.
# - UOIS (fixtures/uois_lab_tabletop, MIT): no labels; the objects are found on the support plane
#   by geometry (`exograsp_sim::real::segment`). Split by scene, decided on the frames' MANIFEST
#   descriptions before any set was made: development image_0000-0004 (the long wooden table in
#   four views, the round dark table), validation image_0005-0008 (the coffee table, the light
#   wooden table).
# - ClearGrasp (CLEARGRASP, default ../shared/data/real/cleargrasp_real_d435, Apache-2.0): the
#   opaque-replica depth with the transparent objects' mask (each connected piece an object), the
#   other objects by geometry. Split: development 000000123 and 000000130 (one wooden table),
#   validation 000000080 and 000000153.
# - ARC 2017 (ARC, default ../shared/data/real/arc2017_mit_princeton, Apache-2.0): the two
#   parallel-jaw views of a tote with their empty-tote frames, whose difference is the objects'
#   mask (`exograsp_sim::real::load::background_mask`). One scene: validation only (decided before
#   any set was made). Its suction frame is left out: the tote is densely filled, the difference
#   from the empty tote is one connected piece, so it names no object. SKIP_ARC=1 leaves ARC out
#   (say so with the figures).
# Not used: TUM and the PCL tutorial frames (2-4 m away, or one object on a floor: no tabletop to
# reach into).
#
# Sets, per split and source: `grasp` for every object of every capture with each seed of SEEDS
# (default "1 2"), or GRASP_PER_CAPTURE objects per capture (drawn by the seed) when set; `withdraw`, `pass-by`, `rest` one per capture (`--per-capture 1`) with
# NOGRASP_SEED (default 1; its objects drawn in turn). Each set is generated once (an existing set
# folder is kept: delete it to regenerate). THREADS (default 2) worker threads per command.
# WIDTH x HEIGHT (default 640x480) is the wrist camera's image; a 640x480 grasp sequence takes
# about 17 MB, a 320x240 one 4 MB.
# Every set's manifest.json lists its captures, the paths drawn and the draws rejected (through an
# object, blocked line of sight, unseen space).
set -euo pipefail

root="$(cd "$(dirname "$0")/../.." && pwd)"
cd "$root"
out="${1:-$root/target/eval/real_grasp}"
mosd="${MOSD:-$root/../shared/data/labelled/mosd_learn}"
cleargrasp="${CLEARGRASP:-$root/../shared/data/real/cleargrasp_real_d435}"
uois="$root/fixtures/uois_lab_tabletop"
seeds="${SEEDS:-1 2}"
nograsp_seed="${NOGRASP_SEED:-1}"
threads="${THREADS:-2}"
width="${WIDTH:-640}"
height="${HEIGHT:-480}"
arc="${ARC:-$root/../shared/data/real/arc2017_mit_princeton}"
grasp_per_capture="${GRASP_PER_CAPTURE:-}"
split="$root/scripts/eval/mosd_split.toml"

if [[ "${SKIP_ARC:-0}" == 1 ]]; then
  echo "real_grasp_sets.sh: SKIP_ARC=1: the ARC sets are left out" >&2
  arc=""
fi
for d in "$mosd" "$cleargrasp" ${arc:+"$arc"}; do
  if [[ ! -d "$d" ]]; then
    echo "real_grasp_sets.sh: $d not found (set MOSD / CLEARGRASP / ARC to the captures' folders)" >&2
    exit 1
  fi
done

if (( 640 % width != 0 || 480 % height != 0 || 640 / width != 480 / height || 6 * width % 640 != 0 )); then
  echo "real_grasp_sets.sh: WIDTH x HEIGHT must be 640x480 divided by 1, 2 or 3 (got ${width}x${height})" >&2
  exit 1
fi
decimation=$(( 6 * width / 640 ))
min_visible=$(( 30 * decimation * decimation ))
mkdir -p "$out"
if (( decimation == 6 )); then : > "$out/eval_args"; else echo "--set cloud.decimation=$decimation" > "$out/eval_args"; fi

echo "== build (release)" >&2
cargo build --release -q -p exograsp --bin exograsp
exograsp="$root/target/release/exograsp"

# link DIR FILE...: symlinks the files into DIR (absolute targets).
link() {
  local dir="$1"
  shift
  mkdir -p "$dir"
  for f in "$@"; do
    [[ -e "$f" ]] || { echo "real_grasp_sets.sh: missing $f" >&2; exit 1; }
    ln -sfn "$(cd "$(dirname "$f")" && pwd)/$(basename "$f")" "$dir/$(basename "$f")"
  done
}

caps="$out/captures"
# mOSD: the frames of each half of the split (lines `split = "..."` then `frames = [...]`).
while read -r half frame; do
  link "$caps/mosd_$half" "$mosd/${frame}_depth.png" "$mosd/${frame}_label.png" "$mosd/intrinsics.json"
done < <(awk -F'"' '
  /^split *=/ { half = ($2 == "development") ? "dev" : "val" }
  /^frames *=/ { for (i = 2; i <= NF; i += 2) print half, $i }' "$split")
for n in 0000 0001 0002 0003 0004; do
  link "$caps/uois_dev" "$uois/image_${n}_depth.png" "$uois/intrinsics.json"
done
for n in 0005 0006 0007 0008; do
  link "$caps/uois_val" "$uois/image_${n}_depth.png" "$uois/intrinsics.json"
done
for n in 000000123 000000130; do
  link "$caps/cleargrasp_dev" "$cleargrasp/$n-opaque-depth-img-mm.png" "$cleargrasp/$n-mask.png" "$cleargrasp/intrinsics.json"
done
for n in 000000080 000000153; do
  link "$caps/cleargrasp_val" "$cleargrasp/$n-opaque-depth-img-mm.png" "$cleargrasp/$n-mask.png" "$cleargrasp/intrinsics.json"
done
sources_val="mosd uois cleargrasp"
if [[ -n "$arc" ]]; then
  for n in 0 1; do
    link "$caps/arc_val" "$arc/paralleljaw-input-$n.depth.png" "$arc/paralleljaw-background-$n.depth.png"
  done
  link "$caps/arc_val" "$arc/intrinsics.json"
  sources_val="$sources_val arc"
fi

# gen HALF SOURCE PROTOCOL SEED [ARGS...]: one set, OUT/HALF/SOURCE_PROTOCOL_sSEED.
gen() {
  local half="$1" source="$2" protocol="$3" seed="$4"
  shift 4
  local set="$out/$half/${source}_${protocol}_s${seed}"
  if [[ -f "$set/manifest.json" ]]; then
    echo "== $set exists, kept" >&2
    return
  fi
  echo "== $set" >&2
  "$exograsp" sim approach --from-real "$caps/${source}_$half" --source-name "$source" \
    --protocol "$protocol" --seed "$seed" --threads "$threads" --width "$width" --height "$height" \
    --min-target-px "$min_visible" --out "$set" --overwrite "$@"
}

for half in dev val; do
  sources="mosd uois cleargrasp"
  [[ "$half" == val ]] && sources="$sources_val"
  for source in $sources; do
    for seed in $seeds; do
      gen "$half" "$source" grasp "$seed" ${grasp_per_capture:+--per-capture "$grasp_per_capture"}
    done
    for protocol in withdraw pass-by rest; do
      gen "$half" "$source" "$protocol" "$nograsp_seed" --per-capture 1
    done
  done
done

# What was made: sequences by protocol and targets without an acceptable path, per set.
python3 - "$out" <<'EOF'
import json, pathlib, sys
out = pathlib.Path(sys.argv[1])
total = {}
for m in sorted(out.glob("*/*/manifest.json")):
    j = json.loads(m.read_text())
    c = j["config"]
    seqs = c["sequences"]
    frames = sum(s["frames"] for s in seqs)
    proto = seqs[0]["protocol"] if seqs else "-"
    key = (m.parent.parent.name, proto)
    t = total.setdefault(key, [0, 0, 0])
    t[0] += len(seqs); t[1] += frames; t[2] += len(c["not_drawn"])
    print(f"{m.parent.parent.name}/{m.parent.name}: {len(seqs)} sequences, {frames} frames, "
          f"{len(c['not_drawn'])} targets without a path")
for (half, proto), (n, f, nd) in sorted(total.items()):
    print(f"total {half} {proto}: {n} sequences, {f} frames, {nd} without a path")
EOF
