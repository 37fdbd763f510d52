"""The simulator: seeded tabletop scenes and approach sequences with ground truth.

The frames are those ``exograsp sim scenes`` / ``exograsp sim approach`` write (same seed, same
options, same depth and truth), returned as :class:`exograsp.Frame` s without writing files:
``frame.truth`` is the ``NAME_gt.json`` dict, with the label image (0 none, 1 table,
2 floor/background, 10 + k object k) under ``frame.truth["label"]``.
"""

from ._native import _sim_approach as approach
from ._native import _sim_objects as objects
from ._native import _sim_scenes as scenes

__all__ = ["approach", "objects", "scenes"]
