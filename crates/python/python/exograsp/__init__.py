"""exograsp: point cloud-based grasping for a soft hand exoskeleton, from Python.

Algorithm 1 of *Point Cloud-based Grasping for Soft Hand Exoskeleton* (depth frame → point
cloud → PROSAC table plane → DBSCAN objects → target → control state) on NumPy depth arrays,
read in place, with the GIL released; every ``--source`` of the CLI as an iterator; the
simulator's frames with ground truth; the accuracy evaluation.

>>> import numpy as np, exograsp
>>> intr = exograsp.Intrinsics(fx=615.0, fy=615.0, cx=319.5, cy=239.5, width=640, height=480)
>>> det = exograsp.Detector(prosac_tau_mm=8)
>>> d = det.detect(np.zeros((480, 640), np.uint16), intr)
>>> d.status
'invalid_frame'
"""

from . import eval, sim
from ._errors import Error, InvalidInputError, NotFoundError
from ._native import (
    Cluster,
    Detection,
    Detector,
    Edge,
    Frame,
    Intrinsics,
    Plane,
    Source,
    Target,
    load_frame,
    open,
    presets,
)

__all__ = [
    "Cluster",
    "Detection",
    "Detector",
    "Edge",
    "Error",
    "eval",
    "Frame",
    "Intrinsics",
    "InvalidInputError",
    "NotFoundError",
    "Plane",
    "Source",
    "Target",
    "load_frame",
    "open",
    "presets",
    "sim",
]
