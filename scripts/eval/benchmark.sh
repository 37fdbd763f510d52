#!/usr/bin/env bash
# Regenerates the seeded synthetic benchmark sets, checks each against its committed digest, and
# scores the detector on them (and on the real mOSD frames when present).
# Usage: scripts/eval/benchmark.sh [OUT_DIR] [-- extra eval args]
# e.g. scripts/eval/benchmark.sh /tmp/bench -- --set target.min_cluster_points=20
#
# Sets (each generated once into OUT_DIR, then reused):
#   scenes_seed11/     1000 single tabletop scenes, seed 11: the target-accuracy benchmark (held
#                      out: generated and scored once the detector's defaults were settled)
#   scenes/            200 scenes, seed 2 (the development set the misses were studied on)
#   scenes_seed1/      50 scenes, seed 1
#   approach/          15 approach sequences, one per object, the object alone on the table
#                      (the paper's RSR protocol: one object handed over at a time), seed 1
#   approach_x3/       45 sequences, 3 per object, seed 3 (the same protocol, more samples)
#   approach_clutter/  15 sequences with 1-4 distractor objects, seed 1 (a harder variant: eq. 14
#                      may pick a distractor nearer the camera than the approached object)
#
# The sets are committed as their commands and seeds plus one SHA-256 digest per set
# (scripts/eval/benchmark.sha256, over every file's path and SHA-256, the manifest.json with the
# generator's version included), so a regenerated set is checked to be the one the README's
# figures were measured on. After a deliberate generator change (or version bump):
# EXOGRASP_UPDATE_BENCHMARK_SUMS=1 scripts/eval/benchmark.sh NEW_EMPTY_DIR (rewrites the digests
# from freshly generated sets; refused if a set folder already exists there).
set -euo pipefail
out="${1:-/tmp/exograsp-bench}"
shift || true
[[ "${1:-}" == "--" ]] && shift
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
sums="$here/benchmark.sha256"
cargo build --release -p exograsp
bin=target/release/exograsp
mkdir -p "$out"
digest() {
  (cd "$out/$1" && find . -type f -print0 | LC_ALL=C sort -z | xargs -0 sha256sum) |
    sha256sum | cut -d' ' -f1
}
gen() {
  if [[ "${EXOGRASP_UPDATE_BENCHMARK_SUMS:-}" == 1 && -e "$out/$1" ]]; then
    echo "benchmark.sh: $out/$1 exists; the digest update hashes freshly generated sets only:" \
      "give an empty OUT_DIR" >&2
    exit 1
  fi
  [[ -d "$out/$1" ]] || "$bin" sim "${@:2}" --out "$out/$1"
  local got want
  got="$(digest "$1")"
  want="$(awk -v s="$1" '$2 == s { print $1 }' "$sums" 2>/dev/null || true)"
  if [[ "${EXOGRASP_UPDATE_BENCHMARK_SUMS:-}" == 1 ]]; then
    { grep -v " $1\$" "$sums" 2>/dev/null || true; echo "$got $1"; } | sort -k2 >"$sums.new"
    mv "$sums.new" "$sums"
  elif [[ -z "$want" ]]; then
    echo "benchmark.sh: no digest for set '$1' in $sums" >&2
    exit 1
  elif [[ "$got" != "$want" ]]; then
    echo "benchmark.sh: set '$1' in $out/$1 differs from the committed one" \
      "(digest $got, $sums has $want): delete the folder to regenerate it, or, after a" \
      "deliberate generator change, rerun with EXOGRASP_UPDATE_BENCHMARK_SUMS=1" >&2
    exit 1
  fi
}
gen scenes_seed11 scenes --count 1000 --seed 11
gen scenes scenes --count 200 --seed 2
gen scenes_seed1 scenes --count 50 --seed 1
gen approach approach --seed 1
gen approach_x3 approach --seed 3 --sequences 3
gen approach_clutter approach --seed 1 --distractors 1-4
for s in scenes_seed11 scenes scenes_seed1; do
  "$bin" eval accuracy "$out/$s" --out "$out/$s.accuracy.json" --overwrite "$@"
done
for s in approach approach_x3 approach_clutter; do
  "$bin" eval rsr "$out/$s" --out "$out/$s.rsr.json" --overwrite "$@"
done
mosd=../shared/data/labelled/mosd_learn
if [[ -d "$mosd" ]]; then
  "$bin" eval accuracy --labels mosd "$mosd" --out "$out/mosd.json" --overwrite "$@"
fi
