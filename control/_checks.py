"""The controllers' input checks: the match set's arrays, the posture, hand and goal, and the
locked joints, each refused with a ValueError that names the problem (``NoLocalModel`` for an
empty match set), shapes here and values in one compiled pass (``control._kernels``)."""

from __future__ import annotations

import numpy as np

from control import _kernels as _k


class NoLocalModel(ValueError):
    """The match set is empty: no classifier covers this posture, so there is no model to invert."""


def vector(x, n, name):
    a = np.asarray(x, dtype=float)
    if a.shape != (n,):
        raise ValueError(f"{name} must have shape ({n},), got {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{name} contains NaN or infinite values: {a}")
    return a


_MESSAGES = {
    _k.BAD_J: "jacobians contain NaN or infinite values",
    _k.NEG_NUM: "numerosity must be non-negative with a positive sum",
    _k.NEG_FIT: "fitness must be non-negative",
}


def checked(jacobians, numerosity, fitness, posture_deg, hand, goal):
    """The controller inputs as contiguous float arrays, or the ValueError that names the problem
    (``NoLocalModel`` for an empty match set). Shapes are checked here, values in one compiled pass."""
    J = np.ascontiguousarray(jacobians, dtype=float)
    if J.size == 0:
        raise NoLocalModel("no classifier for this posture: the match set is empty (M=0)")
    check_map_shape(J, "M")
    m, dh, nj = J.shape
    arrays = [J]
    for x, n, name in ((numerosity, m, "numerosity"), (fitness, m, "fitness"), (posture_deg, nj, "posture_deg"),
                       (hand, dh, "hand"), (goal, dh, "goal")):
        a = np.ascontiguousarray(x, dtype=float)
        if a.shape != (n,):
            raise ValueError(f"{name} must have shape ({n},) to go with jacobians of shape {J.shape} ({dh} hand "
                             f"dimensions, {nj} joints), got {a.shape}")
        arrays.append(a)
    code = _k.first_bad_input(*arrays)
    if code != _k.OK:
        if code in _MESSAGES:
            raise ValueError(_MESSAGES[code])
        name, a = {_k.BAD_NUM: ("numerosity", arrays[1]), _k.BAD_FIT: ("fitness", arrays[2]),
                   _k.BAD_POSTURE: ("posture_deg", arrays[3]), _k.BAD_HAND: ("hand", arrays[4]),
                   _k.BAD_GOAL: ("goal", arrays[5])}[code]
        raise ValueError(f"{name} contains NaN or infinite values: {a}")
    return arrays


def check_map_shape(J, rows):
    if J.ndim != 3 or J.shape[1] not in (2, 3) or J.shape[2] < 1:
        raise ValueError(f"jacobians must have shape ({rows}, d, n) with d = 2 or 3 hand dimensions and n >= 1 "
                         f"joints (the paper's arm: ({rows}, 2, 3)), got {J.shape}")


def checked_locked_joints(locked_joints) -> tuple:
    """``locked_joints`` as a tuple of distinct non-negative ints, or the ValueError naming the bad entry
    (whether each is in range is known only once the Jacobians show the arm's joint count)."""
    try:
        items = tuple(locked_joints)
    except TypeError:
        raise ValueError(f"locked_joints must be a tuple of joint indices, got {locked_joints!r}") from None
    for j in items:
        if isinstance(j, (bool, np.bool_)) or not isinstance(j, (int, np.integer)) or j < 0:
            raise ValueError(f"locked_joints must hold joint indices (integers >= 0), got {j!r} in {items}")
    items = tuple(int(j) for j in items)
    twice = sorted({j for j in items if items.count(j) > 1})
    if twice:
        raise ValueError(f"locked_joints lists joint(s) {twice} more than once: {items}")
    return items
