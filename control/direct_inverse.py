"""Control from a learned direct inverse model (the paper's outlook): no inversion at run time.

The caller hands over the match set of an inverse model at the current posture as arrays:

- ``maps`` (M, n, d): per classifier, the local linear map from the wanted hand change (d = 2 or 3
  hand units) to the n joints' change, in RADIANS per hand unit (the caller converts from the
  model's scaling; ``tasks.inverse_model``);
- ``numerosity`` (M,), ``fitness`` (M,): as for the forward models' match sets.

The command is the fitness-weighted mean map (what XCSF's own system prediction uses) applied to the
full error vector ``goal - hand``, rescaled to ``step_deg`` as every controller's. On a redundant arm
the learned map is a pseudo-inverse (``tasks.inverse_model``: least squares on isotropic babbling),
so its range is the row space of the true Jacobian and ``N = I - B B^+`` projects onto the null
space: the secondary goal (joint-limit avoidance by default) moves there, as in ``PseudoInverse``,
with nothing but the inverse maps. Nothing here knows about XCSF or MuJoCo.
"""
from __future__ import annotations

import numpy as np

from control import _kernels as _k
from control.inverse import Controller, NoLocalModel
from control.null_space import set_null_space_goal

__all__ = ["LocalInverse"]


class LocalInverse(Controller):
    """The joint command of the learned local inverse maps (module docstring).

    ``null_gain`` (default 2.0, the pseudo-inverse's) scales the null-space term ``gain * |B d| * N z``
    with z the descent direction of ``secondary`` ('limits', 'posture' with ``posture_goal_deg``, or
    'none'), as in ``control.inverse.PseudoInverse``; 0 leaves the pure learned inverse. Joints cannot
    be locked: the maps were learned with every joint free, so their command moves all of them.
    """

    def __init__(self, step_deg=1.8, norm="l2", null_gain=2.0, *, joint_ranges_deg, secondary="limits",
                 posture_goal_deg=None, locked_joints=(), approach=None):
        if tuple(locked_joints):
            raise ValueError("the direct inverse model maps a hand change onto every joint; it cannot hold "
                             f"joints still (locked_joints={tuple(locked_joints)}): use pinv on a forward model")
        super().__init__(step_deg, norm, approach=approach)
        set_null_space_goal(self, null_gain, joint_ranges_deg, secondary, posture_goal_deg)

    @property
    def batched(self) -> bool:
        """True: ``commands`` steps episodes side by side, one call each (``Controller.commands_each``:
        numpy's arithmetic, as one episode's call makes it)."""
        return True

    def commands(self, maps, numerosity, fitness, offsets, postures_deg, hands, goals, episodes=None):
        """One step of episodes side by side (``Controller.commands``): episode a's maps are rows
        ``offsets[a]:offsets[a + 1]`` of ``maps`` (S, n, d); each episode by its own call."""
        return self.commands_each(maps, numerosity, fitness, offsets, postures_deg, hands, goals, episodes)

    def mean_map(self, maps, numerosity, fitness) -> np.ndarray:
        """The match set's fitness-weighted mean map (n, d) (numerosity weights if every fitness is 0)."""
        B, num, fit = _checked(maps, numerosity, fitness)[:3]
        return _mean(B, num, fit)

    def raw_command(self, maps, numerosity, fitness, posture_deg, hand, goal):
        """The joint change in degrees before rescaling: ``B d`` plus the null-space term."""
        B, num, fit, posture, hand, goal = _checked(maps, numerosity, fitness, posture_deg, hand, goal)
        n = B.shape[1]
        if len(self._lo) != n:
            raise ValueError(f"the maps move {n} joints but joint_ranges_deg has {len(self._lo)}: give the arm's "
                             "ranges (LocalInverse(joint_ranges_deg=...))")
        mean = _mean(B, num, fit)
        u = mean @ (goal - hand)
        if self.null_gain > 0 and self._kind != _k.SECONDARY_NONE:
            z = _k.secondary_gradient(self._kind, posture, self._target, self._lo, self._hi)
            null = np.eye(n) - mean @ np.linalg.pinv(mean)  # I - B B^+: off the range of B
            u = u + self.null_gain * np.linalg.norm(u) * (null @ z)
        return np.degrees(u)


def _mean(B, num, fit):
    w = fit if fit.sum() > 0 else num
    return np.einsum("m,mij->ij", w / w.sum(), B)


_MESSAGES = {_k.BAD_J: "maps contain NaN or infinite values",
             _k.BAD_NUM: "numerosity contains NaN or infinite values",
             _k.BAD_FIT: "fitness contains NaN or infinite values",
             _k.BAD_POSTURE: "posture_deg contains NaN or infinite values",
             _k.BAD_HAND: "hand contains NaN or infinite values",
             _k.BAD_GOAL: "goal contains NaN or infinite values",
             _k.NEG_NUM: "numerosity must be non-negative with a positive sum",
             _k.NEG_FIT: "fitness must be non-negative"}


def _checked(maps, numerosity, fitness, posture_deg=None, hand=None, goal=None):
    """The inputs as contiguous float arrays (posture, hand and goal: defaults of the right shape when
    not given), or the ValueError naming the problem (``NoLocalModel`` for an empty match set).
    Shapes here, values in one compiled pass (``control._kernels.first_bad_input``)."""
    B = np.ascontiguousarray(maps, dtype=float)
    if B.size == 0:
        raise NoLocalModel("no classifier for this posture: the match set is empty (M=0)")
    if B.ndim != 3 or B.shape[2] not in (2, 3) or B.shape[1] < 1:
        raise ValueError(f"maps must have shape (M, n, d): n joints, d = 2 or 3 hand dimensions (the paper's "
                         f"arm: (M, 3, 2)), got {B.shape}")
    m, n, d = B.shape
    arrays = [B]
    for x, size, name in ((numerosity, m, "numerosity"), (fitness, m, "fitness"), (posture_deg, n, "posture_deg"),
                          (hand, d, "hand"), (goal, d, "goal")):
        a = np.zeros(size) if x is None else np.ascontiguousarray(x, dtype=float)
        if a.shape != (size,):
            raise ValueError(f"{name} must have shape ({size},) to go with maps of shape {B.shape}, got {a.shape}")
        arrays.append(a)
    code = _k.first_bad_input(*arrays)
    if code != _k.OK:
        raise ValueError(_MESSAGES[code])
    return arrays
