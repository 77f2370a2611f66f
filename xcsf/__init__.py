"""XCSF: an accuracy-based learning classifier system for online function approximation.

Rotating hyperellipsoidal conditions, recursive least squares linear predictions, set-size
proportionate tournament selection, compaction, several outputs and, after Butz & Herbort (GECCO
2008), separated inputs: conditions match a context while predictions are computed from another
vector. See :class:`XCSF`.
"""
from .estimator import XCSF
from .io import ModelFileError

__all__ = ["XCSF", "ModelFileError"]
__version__ = "0.1.0"
