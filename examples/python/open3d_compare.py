"""The exograsp detector and an Open3D voxel pipeline on the same frames, side by side.

For each bundled UOIS frame (or the depth files / folders given), both find the table plane and
the objects on it and pick the object nearest the camera (eq. 14):

* exograsp: ``Detector.detect`` (Algorithm 1: decimated cloud, density-weighted PROSAC,
  DBSCAN, PCA) with the default parameters;
* Open3D: the same depth and intrinsics through ``PointCloud.create_from_depth_image`` →
  ``voxel_down_sample(3 mm)`` → ``segment_plane`` (RANSAC, the detector's τ = 10 mm, 1000
  iterations) → ``cluster_dbscan`` on the rest (the detector's ε = 20 mm, min_points = 10).

It prints, per frame, both run times, the angle between the two planes, the object counts and
the distance between the two targets' centroids; then the medians. Run from the repository
root with Open3D and the exograsp wheel installed::

    pip install open3d dist/exograsp-*.whl
    python examples/python/open3d_compare.py [FRAME_OR_DIR ...] [--repeat N]
"""

import argparse
import pathlib
import statistics
import time

import numpy as np
import open3d as o3d

import exograsp

VOXEL_MM = 3.0
TAU_MM = 10.0
EPS_MM = 20.0
MIN_POINTS = 10


def open3d_pipeline(depth, intr, depth_unit_m):
    """Plane (unit normal towards the camera, d_mm), object count, nearest object's centroid."""
    image = o3d.geometry.Image(depth)
    cam = o3d.camera.PinholeCameraIntrinsic(intr.width, intr.height, intr.fx, intr.fy, intr.cx, intr.cy)
    # depth_scale: raw units per output unit; the cloud is in mm like the detector's.
    pcd = o3d.geometry.PointCloud.create_from_depth_image(
        image, cam, depth_scale=1.0 / (depth_unit_m * 1000.0), depth_trunc=1e9
    )
    pcd = pcd.voxel_down_sample(VOXEL_MM)
    (a, b, c, d), inliers = pcd.segment_plane(TAU_MM, 3, 1000)
    n = np.array([a, b, c])
    norm = np.linalg.norm(n)
    n, d = n / norm, d / norm
    if d < 0:
        n, d = -n, -d
    rest = pcd.select_by_index(inliers, invert=True)
    pts = np.asarray(rest.points)
    above = pts @ n + d > TAU_MM  # the camera's side of the table
    rest = rest.select_by_index(np.flatnonzero(above))
    labels = np.asarray(rest.cluster_dbscan(EPS_MM, MIN_POINTS))
    pts = np.asarray(rest.points)
    centroids = [pts[labels == k].mean(axis=0) for k in range(labels.max() + 1 if labels.size else 0)]
    target = min(centroids, key=np.linalg.norm) if centroids else None
    return n, d, len(centroids), target


def timed(fn, repeat):
    best = None
    times = []
    for _ in range(repeat):
        t = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t)
        best = out
    return best, statistics.median(times) * 1e3


def main():
    here = pathlib.Path(__file__).resolve().parents[2]
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("frames", nargs="*", default=[str(here / "fixtures" / "uois_lab_tabletop")])
    ap.add_argument("--repeat", type=int, default=5, help="runs per frame (median time)")
    args = ap.parse_args()
    paths = []
    for f in map(pathlib.Path, args.frames):
        paths += sorted(f.glob("*_depth.png")) if f.is_dir() else [f]
    det = exograsp.Detector()
    rows = []
    print(f"{'frame':<22} {'exograsp ms':>11} {'open3d ms':>10} {'speed-up':>8} {'plane°':>7} "
          f"{'objects':>9} {'target Δ mm':>11}")
    for p in paths:
        f = exograsp.load_frame(p)
        d, t_ex = timed(lambda: det.detect(f.depth, f.intrinsics), args.repeat)
        (n, dd, k, target), t_o3d = timed(lambda: open3d_pipeline(f.depth, f.intrinsics, f.depth_unit_m), args.repeat)
        angle = float("nan")
        if d.plane is not None:
            angle = np.degrees(np.arccos(min(1.0, abs(float(np.dot(d.plane.normal, n))))))
        delta = float("nan")
        if d.target is not None and target is not None:
            delta = float(np.linalg.norm(np.array(d.target.centroid_mm) - target))
        rows.append((t_ex, t_o3d, angle, delta))
        print(f"{p.name:<22} {t_ex:>11.2f} {t_o3d:>10.1f} {t_o3d / t_ex:>7.0f}× {angle:>7.2f} "
              f"{len(d.clusters):>4} / {k:<3} {delta:>11.1f}")
    med = [statistics.median(c) for c in zip(*rows)]
    print(f"{'median':<22} {med[0]:>11.2f} {med[1]:>10.1f} {med[1] / med[0]:>7.0f}× {med[2]:>7.2f} "
          f"{'':>9} {med[3]:>11.1f}")


if __name__ == "__main__":
    main()
