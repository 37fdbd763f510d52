"""Per-frame cost of the binding over the Rust call, on the bundled UOIS frames.

For every frame, ``Detector.detect`` is timed from Python (``perf_counter`` around the call)
and compared with the time the core measured for itself (``timing_ms["total"]``, the same
stages the CLI reports): the difference is what the binding adds — argument checks, the
zero-copy view of the array, releasing and retaking the GIL, the result objects. Prints the
median over all runs. Run with the wheel installed::

    python crates/python/bench/binding_overhead.py [--repeat 50]
"""

import argparse
import pathlib
import statistics
import time

import exograsp


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeat", type=int, default=50)
    args = ap.parse_args()
    here = pathlib.Path(__file__).resolve().parents[3]
    frames = [exograsp.load_frame(p) for p in sorted((here / "fixtures" / "uois_lab_tabletop").glob("*_depth.png"))]
    det = exograsp.Detector()
    for f in frames:  # warm-up: buffers reach their size
        det.detect(f.depth, f.intrinsics)
    over_us, call_ms, core_ms = [], [], []
    for _ in range(args.repeat):
        for f in frames:
            t = time.perf_counter()
            d = det.detect(f.depth, f.intrinsics)
            dt = time.perf_counter() - t
            core = d.timing_ms["total"] / 1e3
            over_us.append((dt - core) * 1e6)
            call_ms.append(dt * 1e3)
            core_ms.append(core * 1e3)
    to_dict_us = []
    for f in frames:
        d = det.detect(f.depth, f.intrinsics)
        t = time.perf_counter()
        d.to_dict()
        to_dict_us.append((time.perf_counter() - t) * 1e6)
    print(f"{len(over_us)} calls over {len(frames)} frames")
    print(f"detect() from Python: median {statistics.median(call_ms):.3f} ms")
    print(f"core's own total:     median {statistics.median(core_ms):.3f} ms")
    print(f"binding overhead:     median {statistics.median(over_us):.1f} µs "
          f"(p90 {statistics.quantiles(over_us, n=10)[-1]:.1f} µs)")
    print(f"to_dict():            median {statistics.median(to_dict_us):.1f} µs")


if __name__ == "__main__":
    main()
