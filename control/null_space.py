"""The null-space goal of the pseudo-inverse controller and of the direct inverse
(``control.inverse.PseudoInverse``, ``control.direct_inverse.LocalInverse``): its checks, and the
arrays the compiled kernels take (``control._kernels``' secondary-goal codes)."""

from __future__ import annotations

import numpy as np

from control import _kernels as _k

__all__ = ["SECONDARY", "set_null_space_goal", "joint_ranges", "posture_goal"]

#: ``PseudoInverse(secondary=...)``: the name of the null-space goal -> its kernel code
SECONDARY = {"limits": _k.SECONDARY_LIMITS, "posture": _k.SECONDARY_POSTURE, "none": _k.SECONDARY_NONE}


def set_null_space_goal(controller, null_gain, joint_ranges_deg, secondary, posture_goal_deg) -> None:
    """Checks and sets a controller's null-space goal (``PseudoInverse`` and the direct inverse's
    ``LocalInverse``): ``null_gain``, ``joint_ranges_deg``, ``secondary``, ``posture_goal_deg`` and the
    arrays the kernels take (``_lo``, ``_hi``, ``_kind``, ``_target``); ValueError naming a bad one."""
    ranges = joint_ranges(joint_ranges_deg)
    if not (np.isfinite(null_gain) and null_gain >= 0):
        raise ValueError(f"null_gain must be >= 0, got {null_gain!r}")
    if not isinstance(secondary, str) or secondary not in SECONDARY:
        raise ValueError(f"secondary must be one of {', '.join(map(repr, SECONDARY))}, got {secondary!r}")
    controller.null_gain = float(null_gain)
    controller.joint_ranges_deg = ranges
    controller.secondary = secondary
    controller.posture_goal_deg = posture_goal(posture_goal_deg, secondary, ranges)
    controller._lo = np.ascontiguousarray(ranges[:, 0])
    controller._hi = np.ascontiguousarray(ranges[:, 1])
    controller._kind = SECONDARY[secondary]
    controller._target = np.zeros(len(ranges)) if controller.posture_goal_deg is None else controller.posture_goal_deg


def joint_ranges(joint_ranges_deg) -> np.ndarray:
    """``joint_ranges_deg`` as an (n, 2) float array of finite [low, high], low < high, or ValueError."""
    ranges = np.asarray(joint_ranges_deg, dtype=float)
    if (ranges.ndim != 2 or ranges.shape[1] != 2 or len(ranges) < 1 or not np.all(np.isfinite(ranges))
            or np.any(ranges[:, 1] <= ranges[:, 0])):
        raise ValueError(f"joint_ranges_deg must be an (n, 2) array of finite [low, high] with low < high, "
                         f"got {ranges!r}")
    return ranges


def posture_goal(goal, secondary, ranges):
    """The comfort posture as a float array inside ``ranges`` (None unless ``secondary='posture'``),
    or the ValueError that names what is wrong with it."""
    if secondary != "posture":
        if goal is not None:
            raise ValueError(f"posture_goal_deg is used only with secondary='posture' (got secondary={secondary!r})")
        return None
    if goal is None:
        raise ValueError("secondary='posture' needs posture_goal_deg: the comfort posture, one angle in degrees "
                         f"per joint ({len(ranges)})")
    g = np.array(goal, dtype=float)
    if g.shape != (len(ranges),):
        raise ValueError(f"posture_goal_deg must have shape ({len(ranges)},), one angle per joint of "
                         f"joint_ranges_deg, got {g.shape}")
    if not np.all(np.isfinite(g)):
        raise ValueError(f"posture_goal_deg contains NaN or infinite values: {g}")
    outside = np.flatnonzero((g < ranges[:, 0]) | (g > ranges[:, 1]))
    if outside.size:
        j = int(outside[0])
        raise ValueError(f"posture_goal_deg joint {j} is {g[j]:g} degrees, outside joint_ranges_deg "
                         f"[{ranges[j, 0]:g}, {ranges[j, 1]:g}]")
    return g
