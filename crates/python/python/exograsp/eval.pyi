import os
from typing import Any, Dict, Mapping, Optional, Sequence, Union

_Path = Union[str, "os.PathLike[str]"]

def accuracy(
    dirs: Union[_Path, Sequence[_Path]],
    config: Union[None, _Path, Mapping[str, Any]] = None,
    preset: Optional[str] = None,
    labels: str = "auto",
    intrinsics: Optional[_Path] = None,
    depth_unit: Optional[float] = None,
    iou: float = 0.5,
    coverage: float = 0.1,
    min_object_px: int = 480,
    min_target_px: Optional[int] = None,
    **overrides: Any,
) -> Dict[str, Any]: ...
