"""Postures in degrees, the testbed's unit for joint angles: checking one, mapping postures onto
[0, 1] over the joint ranges (XCSF's condition input) and back, and ranges shrunk by a border (the
paper's train and test borders). Every function takes the ranges it works in: nothing here knows
which arm they belong to."""
from __future__ import annotations

import math

import numpy as np

__all__ = ["RANGE_SLACK_DEG", "PLANT_SLACK_DEG", "shrink_ranges", "normalise_posture", "denormalise_posture",
           "validate_posture", "measured_postures", "finite_vector"]

#: Positions may sit this far outside a joint range (floating-point round trips) and still count as inside.
RANGE_SLACK_DEG = 1e-9
#: A simulated arm's measured posture may stand this far past a joint limit and counts as at the
#: limit: MuJoCo's limits are soft (an arm pressed against one goes a hair beyond), and an arm moving
#: fast in the continuous plant, or one whose hinge the file leaves unlimited (its range the
#: testbed's [-180, 180]), overshoots a limit by a few degrees before its drive brings it back.
PLANT_SLACK_DEG = 5.0


def shrink_ranges(border: float, ranges) -> np.ndarray:
    """Ranges (n, 2) with ``border`` (a fraction of each range) cut off at both ends: the paper's
    train/test border."""
    border = float(border)
    if not 0.0 <= border < 0.5:
        raise ValueError(f"border must be a fraction in [0, 0.5), got {border}")
    r = np.asarray(ranges, dtype=float)
    width = r[:, 1] - r[:, 0]
    return np.stack([r[:, 0] + border * width, r[:, 1] - border * width], axis=1)


def normalise_posture(posture_deg, ranges) -> np.ndarray:
    """Posture(s) (..., n) in degrees mapped to [0, 1]^n over the ranges (n, 2): XCSF's condition input."""
    r = np.asarray(ranges, dtype=float)
    return (np.asarray(posture_deg, dtype=float) - r[:, 0]) / (r[:, 1] - r[:, 0])


def denormalise_posture(unit, ranges) -> np.ndarray:
    """Inverse of ``normalise_posture``."""
    r = np.asarray(ranges, dtype=float)
    return r[:, 0] + np.asarray(unit, dtype=float) * (r[:, 1] - r[:, 0])


def validate_posture(posture_deg, ranges, name: str = "posture", joint_names=None) -> np.ndarray:
    """Returns the posture as a float array (n,) in degrees (n: the rows of ``ranges``), or raises
    ValueError saying what is wrong (``joint_names`` name the joints in the message).

    Values within ``RANGE_SLACK_DEG`` outside a range (round-off) are clipped onto it rather than refused.
    """
    r = np.asarray(ranges, dtype=float)
    named = joint_names is not None and len(joint_names) == len(r)
    joints = ", ".join(joint_names) if named else f"{len(r)} joints"
    try:
        p = np.asarray(posture_deg, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be {len(r)} numbers ({joints} in degrees), got {posture_deg!r}") from None
    if p.shape != (len(r),):
        raise ValueError(f"{name} must have shape ({len(r)},) ({joints} in degrees), got shape {p.shape}")
    names = joint_names if named else [f"joint {j}" for j in range(len(r))]
    for joint, value, (lo, hi) in zip(names, p, r):
        if not np.isfinite(value):
            raise ValueError(f"{name}: {joint} angle is {value}, not a finite number")
        if not lo - RANGE_SLACK_DEG <= value <= hi + RANGE_SLACK_DEG:
            raise ValueError(f"{name}: {joint} angle {value:g} degrees is outside its range [{lo:g}, {hi:g}]")
    return np.clip(p, r[:, 0], r[:, 1])


def measured_postures(postures_deg, ranges, joint_names, name: str = "posture_deg") -> np.ndarray:
    """Postures (n,) or (k, n) a simulated plant measured, put on the ranges where they stand at most
    ``PLANT_SLACK_DEG`` beyond a limit; ValueError naming the joint of one farther out."""
    p = np.asarray(postures_deg, dtype=float)
    r = np.asarray(ranges, dtype=float)
    outside = (p < r[:, 0] - PLANT_SLACK_DEG) | (p > r[:, 1] + PLANT_SLACK_DEG)
    if outside.any():
        at = np.argwhere(outside)[0]
        j = int(at[-1])
        raise ValueError(f"{name}: {joint_names[j]} angle {p[tuple(at)]:g} degrees is outside its range "
                         f"[{r[j, 0]:g}, {r[j, 1]:g}]")
    return np.clip(p, r[:, 0], r[:, 1])


def finite_vector(x, n: int, name: str) -> np.ndarray:
    """``x`` as a finite float array of shape (n,), or ValueError naming ``name``."""
    try:
        a = np.asarray(x, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be {n} numbers, got {x!r}") from None
    if a.shape != (n,):
        raise ValueError(f"{name} must have shape ({n},), got shape {a.shape}")
    if not all(map(math.isfinite, a.ravel().tolist())):  # 3x cheaper than np.isfinite for a few values
        raise ValueError(f"{name} must be finite, got {a}")
    return a
