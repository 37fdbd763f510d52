"""Type stubs of the native module (``exograsp._native``), re-exported by ``exograsp``."""

import os
from typing import Any, Dict, Iterator, List, Mapping, Optional, Sequence, Tuple, Union

import numpy as np
import numpy.typing as npt

_Path = Union[str, "os.PathLike[str]"]
_Vec3 = Tuple[float, float, float]

def presets() -> List[Tuple[str, List[str]]]:
    """The detector presets: ``[(name, [overrides as --set KEY=VALUE])]``."""

class Intrinsics:
    """Pinhole intrinsics Φ (eq. 2) of a depth image, in pixels."""

    def __init__(
        self,
        fx: float,
        fy: float,
        cx: float,
        cy: float,
        width: int,
        height: int,
        depth_unit_m: Optional[float] = None,
    ) -> None: ...
    @staticmethod
    def from_file(path: _Path, frame: Optional[str] = None) -> "Intrinsics": ...
    @staticmethod
    def from_json(text: str, frame: Optional[str] = None) -> "Intrinsics": ...
    @staticmethod
    def from_dict(
        d: Union[Mapping[str, Any], Sequence[Mapping[str, Any]]], frame: Optional[str] = None
    ) -> "Intrinsics": ...
    @property
    def width(self) -> int: ...
    @property
    def height(self) -> int: ...
    @property
    def fx(self) -> float: ...
    @property
    def fy(self) -> float: ...
    @property
    def cx(self) -> float: ...
    @property
    def cy(self) -> float: ...
    @property
    def depth_unit_m(self) -> Optional[float]: ...
    @property
    def invalid(self) -> List[int]: ...
    def scaled_to(self, width: int, height: int) -> "Intrinsics": ...
    def to_dict(self) -> Dict[str, Any]: ...

class Plane:
    """The table plane π*: n·p + d = 0, mm, camera frame."""

    normal: _Vec3
    d_mm: float
    inliers: int
    iterations: int

class Cluster:
    """One DBSCAN cluster with its PCA: a node of the scene graph G_t."""

    id: int
    points: int
    centroid_mm: _Vec3
    axes: List[_Vec3]
    eigenvalues_mm2: _Vec3
    extent_mm: _Vec3
    bbox_px: Tuple[int, int, int, int]

class Edge:
    """An edge of G_t: the distance between two cluster centroids."""

    a: int
    b: int
    distance_mm: float

class Target:
    """The target of eq. 14."""

    id: int
    centroid_mm: _Vec3
    distance_mm: float
    z_mm: float
    axis_distance_mm: float

class Detection:
    """Everything Algorithm 1 says about one frame."""

    @property
    def status(self) -> str: ...
    @property
    def reason(self) -> Optional[str]: ...
    @property
    def frame(self) -> Optional[str]: ...
    @property
    def n_points(self) -> int: ...
    @property
    def plane(self) -> Optional[Plane]: ...
    @property
    def clusters(self) -> List[Cluster]: ...
    @property
    def point_weight(self) -> float: ...
    @property
    def edges(self) -> List[Edge]: ...
    @property
    def target(self) -> Optional[Target]: ...
    @property
    def control_state(self) -> int: ...
    @property
    def timing_ms(self) -> Dict[str, float]: ...
    def labels(self) -> npt.NDArray[np.uint16]: ...
    def points(self) -> npt.NDArray[np.float32]: ...
    def to_dict(self) -> Dict[str, Any]: ...
    def to_json(self) -> str: ...

class Detector:
    """Algorithm 1 of the paper on depth frames (one detector per thread)."""

    def __init__(
        self,
        config: Union[None, _Path, Mapping[str, Any]] = None,
        preset: Optional[str] = None,
        **overrides: Any,
    ) -> None: ...
    def detect(
        self,
        depth: Union[npt.NDArray[np.uint16], npt.NDArray[np.float32], npt.NDArray[np.float64]],
        intrinsics: Union[Intrinsics, Mapping[str, Any]],
        depth_unit: Optional[float] = None,
        *,
        frame: Optional[str] = None,
        labels: bool = False,
        points: bool = False,
    ) -> Detection: ...
    @property
    def config(self) -> Dict[str, Any]: ...
    def config_toml(self) -> str: ...

class Frame:
    """One depth frame of a source (raw ``uint16`` depth, intrinsics with the unit, clock)."""

    depth: npt.NDArray[np.uint16]
    intrinsics: Intrinsics
    depth_unit_m: float
    timestamp_s: float
    frame_number: int
    origin: str
    truth: Optional[Dict[str, Any]]

class Source(Iterator[Frame]):
    """A stream of frames from a ``--source`` spec; an iterator and a context manager."""

    def __iter__(self) -> "Source": ...
    def __next__(self) -> Frame: ...
    def __enter__(self) -> "Source": ...
    def __exit__(self, *args: Any) -> bool: ...
    def close(self) -> None: ...
    @property
    def nominal_fps(self) -> Optional[float]: ...
    @property
    def closed(self) -> bool: ...

def open(spec: str) -> Source:
    """Opens a ``--source`` spec (``bag:FILE``, ``dir:PATH``, ``sim:approach…``, ``realsense…``)."""

def load_frame(
    path: _Path, intrinsics: Optional[_Path] = None, depth_unit: Optional[float] = None
) -> Frame:
    """Reads one depth file (16-bit PNG or ``.npy``) as ``exograsp detect FILE`` does."""
