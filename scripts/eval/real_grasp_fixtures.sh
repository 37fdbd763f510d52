#!/usr/bin/env bash
# Short whole-protocol sequences rendered from committed real captures (`exograsp sim approach
# --from-real`), the fixtures of fixtures/real_grasp/ (see its README.md for what each shows).
#
#   scripts/eval/real_grasp_fixtures.sh [OUT_DIR]     (default fixtures/real_grasp)
#
# Only captures whose licence lets them be redistributed: UOIS (fixtures/uois_lab_tabletop, MIT)
# and ClearGrasp (fixtures/cleargrasp_real_d435 with the transparent objects' mask copied to
# fixtures/real_grasp/masks/, Apache-2.0). Never mOSD.
#
# Each fixture is one set of one sequence: 320x240 (score them with `--set cloud.decimation=3`,
# the default detector's grid at 640x480 with decimation 6), 10 Hz, reach 2.5-3.5 s, hold 3 s,
# lift 0.8 s, palm-down 1 s. A fixture folder that exists is replaced.
set -euo pipefail

root="$(cd "$(dirname "$0")/../.." && pwd)"
cd "$root"
out="${1:-$root/fixtures/real_grasp}"
uois="$root/fixtures/uois_lab_tabletop"
cleargrasp="$root/fixtures/cleargrasp_real_d435"
masks="$root/fixtures/real_grasp/masks"

echo "== build (release)" >&2
cargo build --release -q -p exograsp --bin exograsp
exograsp="$root/target/release/exograsp"

common=(--width 320 --height 240 --min-target-px 270 --reach-s 2.5..3.5 --lift-s 0.8
  --palm-down-s 1 --per-capture 1 --threads 2 --overwrite)

# fixture NAME PROTOCOL SEED CAPTURE [ARGS...]: OUT/NAME, one sequence drawn with SEED.
fixture() {
  local name="$1" protocol="$2" seed="$3" capture="$4"
  shift 4
  echo "== $out/$name" >&2
  "$exograsp" sim approach --from-real "$capture" --protocol "$protocol" --seed "$seed" \
    "${common[@]}" --out "$out/$name" "$@"
}

fixture uois_0000_grasp grasp 1 "$uois/image_0000_depth.png"
fixture uois_0003_grasp_tall grasp 2 "$uois/image_0003_depth.png"
fixture uois_0008_grasp_large grasp 2 "$uois/image_0008_depth.png"
fixture uois_0002_grasp_neighbour grasp 3 "$uois/image_0002_depth.png"
fixture uois_0000_rest rest 7 "$uois/image_0000_depth.png"
fixture cleargrasp_0130_grasp_neighbour grasp 2 "$cleargrasp/000000130-opaque-depth-img-mm.png" \
  --labels mask --label-file "$masks/000000130-mask.png" --source-name cleargrasp_real_d435

du -sh "$out"/*/ >&2
