#!/usr/bin/env python3
"""Does visualisation slow `exograsp run`? Real-time runs with and without `--rerun-save`.

For each frame rate (the paper's 10 fps, and 30 fps) and each setting (no visualisation,
Rerun saving to a file), runs `exograsp run` in real time on the simulator's approach sequence
(640x480, rendered live at the given rate) or on a frame folder, REPS times, and prints the
medians over the runs of what the run's own end summary (`--log`, type `end`) reports:
frames processed and dropped (a newer frame arrived before the loop took the older one),
processing rate, latency frame -> servo command, the loop's processing time, and, with
visualisation, what handing a frame to it cost the loop and how many frames it skipped.

    cargo build --release -p exograsp --features rerun
    python3 crates/viz/benches/run_rate.py target/release/exograsp [REPS] [--source SRC]

Needs a binary built with `--features rerun` for the visualisation rows (without it they are
reported as unavailable). Python standard library only; not part of the product.
"""

import json
import os
import re
import statistics
import subprocess
import sys
import tempfile


def run_once(exe, source, fps, frames, rerun, tmp, tag):
    log = os.path.join(tmp, f"{tag}.jsonl")
    rrd = os.path.join(tmp, f"{tag}.rrd")
    args = [exe, "run", "--source", source, "--fps", str(fps), "--quiet", "--log", log]
    if source.startswith("sim:"):
        args += ["--sim-frames", str(frames)]
    if rerun:
        args += ["--rerun-save", rrd]
    p = subprocess.run(args, capture_output=True, text=True)
    if p.returncode != 0:
        return None, p.stderr.strip().splitlines()[-1:] or ["failed"]
    end = None
    with open(log) as f:
        for line in f:
            v = json.loads(line)
            if v.get("type") == "end":
                end = v["summary"]
    skipped = None
    m = re.search(r"(\d+) frames logged, (\d+) skipped", p.stderr)
    if m:
        skipped = int(m.group(2))
    out = {
        "processed": end["frames_processed"],
        "dropped": end["delivery"]["dropped"],
        "fps": end["processing_fps"],
        "lat_p50": end["latency_p50_ms"],
        "lat_p99": end["latency_p99_ms"],
        "proc_p50": end["processing_p50_ms"],
        "handoff_p50": end.get("viz_handoff_p50_ms"),
        "handoff_p99": end.get("viz_handoff_p99_ms"),
        "viz_skipped": skipped,
        "rrd_bytes": os.path.getsize(rrd) if rerun and os.path.exists(rrd) else None,
    }
    for f in (log, rrd):
        if os.path.exists(f):
            os.remove(f)
    return out, None


def med(rows, key):
    xs = [r[key] for r in rows if r[key] is not None]
    return statistics.median(xs) if xs else None


def fmt(x, nd=1):
    return "-" if x is None else f"{x:.{nd}f}"


def main():
    argv = sys.argv[1:]
    if not argv:
        print(__doc__)
        sys.exit(2)
    source = "sim:approach:banana"
    if "--source" in argv:
        i = argv.index("--source")
        source = argv[i + 1]
        del argv[i : i + 2]
    exe = argv[0]
    reps = int(argv[1]) if len(argv) > 1 else 3
    print(f"machine: {os.cpu_count()} cores, load average {os.getloadavg()[0]:.1f} at start")
    print(f"source: {source}, {reps} runs per row, medians over the runs")
    print(
        "| fps | visualisation | frames processed | dropped | processing fps | latency p50 / p99 ms "
        "| processing p50 ms | hand-off p50 / p99 ms | skipped by viz | .rrd MB |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|")
    with tempfile.TemporaryDirectory() as tmp:
        for fps in (10, 30):
            frames = 100 if fps == 10 else 300  # 10 s each
            for rerun in (False, True):
                rows, err = [], None
                for k in range(reps):
                    r, err = run_once(exe, source, fps, frames, rerun, tmp, f"{fps}-{rerun}-{k}")
                    if r is None:
                        break
                    rows.append(r)
                name = "Rerun --rerun-save" if rerun else "none"
                if not rows:
                    print(f"| {fps} | {name} | unavailable: {' '.join(err)} |||||||||")
                    continue
                rrd = med(rows, "rrd_bytes")
                print(
                    f"| {fps} | {name} | {fmt(med(rows, 'processed'), 0)} | "
                    f"{fmt(med(rows, 'dropped'), 0)} | {fmt(med(rows, 'fps'))} | "
                    f"{fmt(med(rows, 'lat_p50'))} / {fmt(med(rows, 'lat_p99'))} | "
                    f"{fmt(med(rows, 'proc_p50'))} | "
                    f"{fmt(med(rows, 'handoff_p50'), 2)} / {fmt(med(rows, 'handoff_p99'), 2)} | "
                    f"{fmt(med(rows, 'viz_skipped'), 0)} | "
                    f"{fmt(None if rrd is None else rrd / 1e6)} |"
                )
    print(f"load average {os.getloadavg()[0]:.1f} at the end")


if __name__ == "__main__":
    main()
