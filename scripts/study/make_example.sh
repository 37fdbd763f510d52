#!/usr/bin/env bash
# Regenerates examples/study/: a SYNTHETIC, seeded data set and its reports.
# Run from the repository root after `cargo build -p exograsp`.
set -euo pipefail
BIN=${EXOGRASP:-target/debug/exograsp}
OUT=examples/study
"$BIN" study simulate --seed 1 --participant-count 10 --out "$OUT/trials.csv" \
  --participant-table-out "$OUT/participants.csv" --rom-out "$OUT/rom_angles.csv" --overwrite
"$BIN" study plan --participant-count 10 --seed 1 --out "$OUT/plan.csv" --overwrite
"$BIN" study report "$OUT/trials.csv" --participant-table "$OUT/participants.csv" --out "$OUT/report" --overwrite
"$BIN" study rom "$OUT/rom_angles.csv" --out "$OUT/rom" --overwrite > /dev/null
"$BIN" study table1 > "$OUT/table1_consistency.md"
