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
from control.inverse import DEFAULT_JOINT_RANGES_DEG, Controller, NoLocalModel, _vector, set_null_space_goal

__all__ = ["LocalInverse"]


class LocalInverse(Controller):
    """The joint command of the learned local inverse maps (module docstring).

    ``null_gain`` (default 2.0, the pseudo-inverse's) scales the null-space term ``gain * |B d| * N z``
    with z the descent direction of ``secondary`` ('limits', 'posture' with ``posture_goal_deg``, or
    'none'), as in ``control.inverse.PseudoInverse``; 0 leaves the pure learned inverse. Joints cannot
    be locked: the maps were learned with every joint free, so their command moves all of them.
    """

    def __init__(self, step_deg=1.8, norm="l2", null_gain=2.0, joint_ranges_deg=DEFAULT_JOINT_RANGES_DEG, *,
                 secondary="limits", posture_goal_deg=None, locked_joints=()):
        if tuple(locked_joints):
            raise ValueError("the direct inverse model maps a hand change onto every joint; it cannot hold "
                             f"joints still (locked_joints={tuple(locked_joints)}): use pinv on a forward model")
        super().__init__(step_deg, norm)
        set_null_space_goal(self, null_gain, joint_ranges_deg, secondary, posture_goal_deg)

    @property
    def batched(self) -> bool:
        """False: one episode per call (``run_suite`` runs it test after test)."""
        return False

    def mean_map(self, maps, numerosity, fitness) -> np.ndarray:
        """The match set's fitness-weighted mean map (n, d) (numerosity weights if every fitness is 0)."""
        B, num, fit = _checked_maps(maps, numerosity, fitness)
        w = fit if fit.sum() > 0 else num
        return np.einsum("m,mij->ij", w / w.sum(), B)

    def raw_command(self, maps, numerosity, fitness, posture_deg, hand, goal):
        """The joint change in degrees before rescaling: ``B d`` plus the null-space term."""
        B = self.mean_map(maps, numerosity, fitness)
        n, dims = B.shape
        if len(self._lo) != n:
            raise ValueError(f"the maps move {n} joints but joint_ranges_deg has {len(self._lo)}: give the arm's "
                             "ranges (LocalInverse(joint_ranges_deg=...))")
        posture = _vector(posture_deg, n, "posture_deg")
        d = _vector(goal, dims, "goal") - _vector(hand, dims, "hand")
        u = B @ d
        if self.null_gain > 0 and self._kind != _k.SECONDARY_NONE:
            z = _k.secondary_gradient(self._kind, np.ascontiguousarray(posture), self._target, self._lo, self._hi)
            null = np.eye(n) - B @ np.linalg.pinv(B)
            u = u + self.null_gain * np.linalg.norm(u) * (null @ z)
        return np.degrees(u)


def _checked_maps(maps, numerosity, fitness):
    B = np.asarray(maps, dtype=float)
    if B.size == 0:
        raise NoLocalModel("no classifier for this posture: the match set is empty (M=0)")
    if B.ndim != 3 or B.shape[2] not in (2, 3) or B.shape[1] < 1:
        raise ValueError(f"maps must have shape (M, n, d): n joints, d = 2 or 3 hand dimensions (the paper's "
                         f"arm: (M, 3, 2)), got {B.shape}")
    if not np.all(np.isfinite(B)):
        raise ValueError("maps contain NaN or infinite values")
    out = [B]
    for x, name in ((numerosity, "numerosity"), (fitness, "fitness")):
        a = np.asarray(x, dtype=float)
        if a.shape != (B.shape[0],):
            raise ValueError(f"{name} must have shape ({B.shape[0]},) to go with maps of shape {B.shape}, "
                             f"got {a.shape}")
        if not np.all(np.isfinite(a)):
            raise ValueError(f"{name} contains NaN or infinite values: {a}")
        if np.any(a < 0):
            raise ValueError(f"{name} must be non-negative, got {a}")
        out.append(a)
    if out[1].sum() <= 0:
        raise ValueError("numerosity must be non-negative with a positive sum")
    return out

