#!/usr/bin/env bash
# Regenerates the seeded synthetic benchmark sets and scores the detector on them (and on the
# real mOSD frames when present). Usage: scripts/eval/benchmark.sh [OUT_DIR] [-- extra eval args]
# e.g. scripts/eval/benchmark.sh /tmp/bench -- --set target.min_cluster_points=20
#
# Sets (each generated once into OUT_DIR, then reused):
#   scenes/            200 single tabletop scenes, seed 2 (target accuracy, plane IoU, recall)
#   scenes_seed1/      50 scenes, seed 1
#   approach/          15 approach sequences, one per object, the object alone on the table
#                      (the paper's RSR protocol: one object handed over at a time), seed 1
#   approach_x3/       45 sequences, 3 per object, seed 3 (the same protocol, more samples)
#   approach_clutter/  15 sequences with 1-4 distractor objects, seed 1 (a harder variant: eq. 14
#                      may pick a distractor nearer the camera than the approached object)
set -euo pipefail
out="${1:-/tmp/exograsp-bench}"
shift || true
[[ "${1:-}" == "--" ]] && shift
cargo build --release -p exograsp
bin=target/release/exograsp
mkdir -p "$out"
gen() { [[ -d "$out/$1" ]] || "$bin" sim "${@:2}" --out "$out/$1"; }
gen scenes scenes --count 200 --seed 2
gen scenes_seed1 scenes --count 50 --seed 1
gen approach approach --seed 1
gen approach_x3 approach --seed 3 --sequences 3
gen approach_clutter approach --seed 1 --distractors 1-4
for s in scenes scenes_seed1; do
  "$bin" eval accuracy "$out/$s" --json "$out/$s.accuracy.json" --overwrite "$@"
done
for s in approach approach_x3 approach_clutter; do
  "$bin" eval rsr "$out/$s" --json "$out/$s.rsr.json" --overwrite "$@"
done
mosd=../shared/data/labelled/mosd_learn
if [[ -d "$mosd" ]]; then
  "$bin" eval accuracy --labels mosd "$mosd" --json "$out/mosd.json" --overwrite "$@"
fi
