#!/usr/bin/env bash
# Scores the detector on objects that touch: generates seeded sets of every layout of
# `exograsp sim scenes --layout` other than `random` (objects side by side 0-3 mm apart, stacked
# on a top face, against a wall at the table's edge, all three in one scene), runs
# `exograsp eval accuracy` on each and prints one line per set and one per layout over its seeds:
# target accuracy, instance recall, the pair separation rate of contact and stack pairs (both
# objects best-matched by different clusters; crates/eval/src/touching.rs) and the recall of the
# objects against the wall.
#
# Usage: scripts/eval/touching.sh [OUT_DIR] [-- extra eval args]
#   e.g. scripts/eval/touching.sh /tmp/touching -- --set dbscan.eps_mm=8
# Environment: EXOGRASP_TOUCHING_SEEDS (default "1 2 3"), EXOGRASP_TOUCHING_COUNT (scenes per
# set, default 100), EXOGRASP_TOUCHING_LAYOUTS (default "contact stack wall mixed").
#
# Sets (generated once into OUT_DIR/LAYOUT_seedN, then reused; delete a folder to regenerate):
# all 15 objects, 2-6 per scene (mixed: 5-6), 640x480, D415 noise, the layout's default counts
# (contact: 1 pair, stack: 1 stack, wall: 2 wall objects, mixed: one of each). Several seeds per
# layout, so that a change is judged on sets it was not tuned on.
set -euo pipefail
out="${1:-/tmp/exograsp-touching}"
shift || true
[[ "${1:-}" == "--" ]] && shift
seeds="${EXOGRASP_TOUCHING_SEEDS:-1 2 3}"
count="${EXOGRASP_TOUCHING_COUNT:-100}"
layouts="${EXOGRASP_TOUCHING_LAYOUTS:-contact stack wall mixed}"
cargo build --release -p exograsp
bin=target/release/exograsp
mkdir -p "$out"
results="$out/results.tsv"
: >"$results"
for layout in $layouts; do
  for seed in $seeds; do
    set_dir="$out/${layout}_seed$seed"
    if [[ ! -d "$set_dir" ]]; then
      "$bin" sim scenes --layout "$layout" --object-set all --count "$count" --seed "$seed" \
        --out "$set_dir"
    fi
    "$bin" eval accuracy "$set_dir" --out "$set_dir.accuracy.json" --overwrite "$@" \
      >"$set_dir.accuracy.txt"
    # One TSV line from the table: layout seed frames correct with_target recalled evaluated
    # contact_split contact_scored contact_pairs stack_split stack_scored stack_pairs
    # wall_recalled wall_evaluated wall_objects
    awk -v layout="$layout" -v seed="$seed" '
      function frac(s, parts) { gsub(/[()]/, "", s); split(s, parts, "/"); return parts[1] " " parts[2] }
      $1 == "frames" && NF == 2 { frames = $2 }
      $1 == "target" && $2 == "accuracy" { target = frac($4) }
      $1 == "instance" && $2 == "recall" { recall = frac($4) }
      $1 == "touching" && $2 == "pairs" { in_pairs = 1; next }
      in_pairs && $1 == "contact" { contact = $4 " " $3 " " $2 }
      in_pairs && $1 == "stack" { stack = $4 " " $3 " " $2 }
      $1 == "objects" && $2 == "against" { wall = frac($7) " " $9 }
      END {
        if (contact == "") contact = "0 0 0"
        if (stack == "") stack = "0 0 0"
        if (wall == "") wall = "0 0 0"
        print layout, seed, frames, target, recall, contact, stack, wall
      }' "$set_dir.accuracy.txt" >>"$results"
  done
done
awk '
  function rate(a, b) { return b > 0 ? sprintf("%.3f", a / b) : "-" }
  function line(name, seed, v) {
    printf "%-8s %-5s %6d  %7s  %7s  %7s %9s  %7s %9s  %7s %9s\n", name, seed, v[1],
      rate(v[2], v[3]), rate(v[4], v[5]), rate(v[6], v[7]), v[6] "/" v[7], rate(v[9], v[10]),
      v[9] "/" v[10], rate(v[12], v[13]), v[12] "/" v[13]
  }
  BEGIN {
    printf "%-8s %-5s %6s  %7s  %7s  %17s  %17s  %17s\n", "layout", "seed", "frames", "tgt acc",
      "recall", "contact sep", "stack sep", "wall recall"
  }
  {
    for (i = 3; i <= NF; i++) v[i - 2] = $i
    line($1, $2, v)
    if (!($1 in seen)) { seen[$1] = 1; order[++n] = $1 }
    for (i = 3; i <= NF; i++) total[$1, i - 2] += $i
  }
  END {
    print ""
    for (k = 1; k <= n; k++) {
      for (i = 1; i <= 14; i++) t[i] = total[order[k], i]
      line(order[k], "all", t)
    }
  }' "$results"
echo "(tgt acc: target accuracy; recall: instance recall at IoU >= 0.5; sep: pair separation" \
  "rate, split / scored pairs; wall recall: recall of the objects against the wall)"
echo "reports: $out/*.accuracy.txt, $out/*.accuracy.json"
