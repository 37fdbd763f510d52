from typing import List, Optional, Tuple

from ._native import Frame

def scenes(
    count: int,
    seed: int = 0,
    width: int = 640,
    height: int = 480,
    objects: Optional[str] = None,
    object_set: str = "all",
    min_objects: int = 2,
    max_objects: int = 6,
    noise: bool = True,
    wall: bool = False,
    min_visible_px: Optional[int] = None,
) -> List[Frame]: ...
def approach(
    object: str = "banana",
    seed: int = 0,
    frames: Optional[int] = None,
    fps: float = 10.0,
    width: int = 640,
    height: int = 480,
    protocol: str = "approach",
    distractors: Tuple[int, int] = (0, 0),
    objects: Optional[str] = None,
    object_set: str = "all",
    grasp_range_mm: float = 400.0,
    approached_not_nearest: bool = False,
    noise: bool = True,
    wall: bool = False,
    min_visible_px: Optional[int] = None,
) -> List[Frame]: ...
def objects() -> List[Tuple[str, str, str]]: ...
