"""Stand-ins for numpy views into MuJoCo's data where no view exists (``ArmPhysics._fast_views``):
the arm's joints where they are not consecutive in ``qpos``, the hand in an oblique plane's
coordinates. The tight loops read and write them as they would a view."""
from __future__ import annotations

import numpy as np

__all__ = ["IndexedView", "ProjectedView"]


class IndexedView:
    """A writable, readable stand-in for a view of non-consecutive entries (``base[index]``)."""

    def __init__(self, base: np.ndarray, index: np.ndarray):
        self.base, self.index = base, index

    def __getitem__(self, key):
        return self.base[self.index][key]

    def __setitem__(self, key, value):
        if key != slice(None):
            raise IndexError("only [:] is supported")
        self.base[self.index] = value


class ProjectedView:
    """A read-only stand-in for a view of a world point in an oblique plane's coordinates."""

    def __init__(self, xyz: np.ndarray, basis: np.ndarray):
        self.xyz, self.basis = xyz, basis

    def __array__(self, dtype=None, copy=None):
        out = self.basis @ self.xyz
        return out if dtype is None else out.astype(dtype)
