"""Summary of a soak run (scripts/bench/soak.sh): RSS, lost records, latency per window, and
the time from each injected fault to the supervisor's fault event.

    python3 scripts/bench/soak_report.py LOG.jsonl RSS.txt
"""
import json
import math
import sys


def pct(values, p):
    if not values:
        return float("nan")
    v = sorted(values)
    return v[max(1, math.ceil(p * len(v))) - 1]


def main(log_path, rss_path):
    frames, injects, faults, end = [], [], [], None
    with open(log_path) as f:
        for line in f:
            r = json.loads(line)
            t = r.get("type")
            if t == "frame":
                frames.append((r["time_s"], r.get("latency_ms")))
            elif t == "inject":
                injects.append((r["time_s"], r["kind"]))
            elif t == "event" and r["event"].get("event") == "fault":
                faults.append((r["time_s"], r["event"].get("fault")))
            elif t == "end":
                end = r
    processed = end["summary"]["frames_processed"] if end else None
    print(f"frame records: {len(frames)}; frames processed (end record): {processed}; "
          f"lost records: {None if processed is None else processed - len(frames)}")
    window = 300.0
    last = frames[-1][0] if frames else 0.0
    print("latency frame -> command per 5-minute window (ms):")
    w = 0.0
    while w < last:
        lat = [l for t, l in frames if w <= t < w + window and l is not None]
        if lat:
            print(f"  {w/60:5.0f}-{(w+window)/60:3.0f} min: n {len(lat):6d}  "
                  f"p50 {pct(lat, .5):6.2f}  p99 {pct(lat, .99):6.2f}  max {max(lat):7.2f}")
        w += window
    rss = [tuple(map(int, l.split())) for l in open(rss_path) if l.strip()]
    if rss:
        warm = [r for r in rss if r[0] >= 300] or rss
        t0, k0 = warm[0]
        t1, k1 = warm[-1]
        # Least-squares slope over every sample after warm-up (single samples swing by a frame
        # buffer or two as frames are allocated and freed).
        n = len(warm)
        mt = sum(t for t, _ in warm) / n
        mk = sum(k for _, k in warm) / n
        var = sum((t - mt) ** 2 for t, _ in warm)
        slope = (sum((t - mt) * (k - mk) for t, k in warm) / var * 60) if var > 0 else 0.0
        ks = [k for _, k in warm]
        print(f"RSS: {rss[0][1]} KiB at {rss[0][0]} s; after warm-up ({t0}-{t1} s, {n} samples) "
              f"{min(ks)}-{max(ks)} KiB, mean {mk:.0f} KiB, fitted slope {slope:+.1f} KiB/min")
    print(f"injections: {len(injects)}; supervisor faults: {len(faults)}")
    by_kind = {}
    for t, kind in injects:
        after = [ft - t for ft, _ in faults if t - 1e-6 <= ft <= t + 2.0]
        by_kind.setdefault(kind, []).append(after[0] if after else None)
    for kind, delays in sorted(by_kind.items()):
        got = [d for d in delays if d is not None]
        med = f"{pct(got, .5) * 1000:.0f} ms" if got else "-"
        worst = f"{max(got) * 1000:.0f} ms" if got else "-"
        print(f"  {kind:9s}: {len(got)}/{len(delays)} faulted within 2 s; "
              f"injection -> fault median {med}, max {worst}")


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2])
