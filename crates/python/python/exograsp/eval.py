"""The evaluation: target accuracy and segmentation scores on labelled sets.

``accuracy(dirs, ...)`` is ``exograsp eval accuracy DIR... --format json`` as a dict.
"""

from ._native import _eval_accuracy as accuracy

__all__ = ["accuracy"]
