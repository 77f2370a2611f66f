"""Which goals an arm can reach: the posture inside the joint ranges whose hand comes closest to a goal.

Why: to refuse goals no run could reach before a run starts (the joint limits leave holes in the
workspace, e.g. near the base and behind the shoulder of the paper's arm), and, with some joints held
still (a locked joint), to tell which goals the rest of the arm can still reach.

One method for every arm: the ``n_candidates`` postures of a candidate pool whose hands lie nearest
the goal (found with a k-d tree), each refined by Levenberg-Marquardt steps with the joints clipped
to their ranges (a joint pressed against a limit is frozen for that step; a step is kept only if it
brings the hand closer). The pool: a 5-degree grid over the ranges for up to 3 joints (at most 2.5
degrees per joint from any posture); ``POOL_SIZE`` uniform random postures (a fixed seed) for more
joints, where a grid would hold millions. For reachable goals the distance comes out ~1e-12; for
unreachable ones it is a local optimum, an upper bound on the true nearest distance.

Kinematics: the paper's arm (``arm=None``) uses the formula of SPEC section 3
(``tasks.arm.forward_kinematics``, ``analytic_jacobian``); any other arm its MuJoCo model (the hand
site's position and ``mj_jacSite``).
"""
from __future__ import annotations

import functools

import mujoco
import numpy as np
from numpy.typing import ArrayLike

from tasks import paper_arm
from tasks.physics import ArmLike, ArmPhysics, arm_spec, utility_physics
from tasks.postures import finite_vector

__all__ = ["POOL_SIZE", "closest_postures", "closest_posture"]

#: Candidate postures drawn for arms of more than 3 joints.
POOL_SIZE = 20_000
_GRID_STEP_DEG = 5.0
_POOL_SEED = 0


class _PaperKinematics:
    """The paper's arm by its formula (SPEC section 3)."""

    ranges_deg = paper_arm.JOINT_RANGES_DEG
    dims = 2

    @staticmethod
    def hands(q_deg):
        return paper_arm.forward_kinematics(q_deg)

    @staticmethod
    def jacobians(q_deg):
        return paper_arm.analytic_jacobian(q_deg)


class _MujocoKinematics:
    """Any arm by MuJoCo: hand positions and hand Jacobians (per radian) of postures, row by row,
    on a physics of its own (the arm's physics' accessors, so every hand point and plane is read as
    the tasks read it)."""

    def __init__(self, physics: ArmPhysics):
        self.physics = physics.copy(share_model=True)
        self.ranges_deg = physics.joint_ranges_deg()
        self.dims = physics.spec.hand_dims
        self._n = physics.spec.n_joints

    def hands(self, q_deg):
        q = np.radians(np.asarray(q_deg, dtype=float).reshape(-1, self._n))
        m, d = self.physics.model.ptr, self.physics.data.ptr
        qpos, hand = self.physics._fast_views()
        out = np.empty((len(q), self.dims))
        for i, row in enumerate(q):
            qpos[:] = row
            mujoco.mj_kinematics(m, d)
            out[i] = hand
        return out

    def jacobians(self, q_deg):
        q = np.radians(np.asarray(q_deg, dtype=float).reshape(-1, self._n))
        qpos, _ = self.physics._fast_views()
        out = np.empty((len(q), self.dims, self._n))
        for i, row in enumerate(q):
            qpos[:] = row
            out[i] = self.physics.hand_jacobian()
        return out


@functools.lru_cache(maxsize=8)
def _kinematics(arm_key):
    if arm_key is None:
        return _PaperKinematics()
    return _MujocoKinematics(utility_physics(_SPECS[arm_key]))


#: The arms seen, by key (what ``_kinematics`` builds from).
_SPECS: dict = {}


def _arm_key(arm):
    """None for the paper's arm (its formula), else the arm's key (``ArmSpec.key``)."""
    if arm is None:
        return None
    spec = arm_spec(arm)
    if paper_arm.is_paper_arm(spec):
        return None
    _SPECS[spec.key] = spec
    return spec.key


@functools.lru_cache(maxsize=16)
def _pool(arm_key, ranges_bytes: bytes):
    """(postures (m, n), k-d tree of their hands) for the ranges (m, n: rows of ``ranges``)."""
    from scipy.spatial import cKDTree

    kin = _kinematics(arm_key)
    ranges = np.frombuffer(ranges_bytes).reshape(-1, 2)
    if len(ranges) <= 3:
        axes = [np.linspace(lo, hi, int(np.ceil((hi - lo) / _GRID_STEP_DEG)) + 1) for lo, hi in ranges]
        postures = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, len(ranges))
    else:
        postures = np.random.default_rng(_POOL_SEED).uniform(ranges[:, 0], ranges[:, 1],
                                                             size=(POOL_SIZE, len(ranges)))
    return postures, cKDTree(kin.hands(postures))


def closest_postures(goals: ArrayLike, arm: ArmLike = None, ranges_deg: ArrayLike | None = None,
                     n_candidates: int = 16, iterations: int = 60,
                     chunk: int = 4096, stop_below: float | None = None) -> tuple[np.ndarray, np.ndarray]:
    """For each of k goals (k, d): the posture (degrees) inside the ranges whose hand comes closest
    and that distance: (postures (k, n), distances (k,)). Method: the module docstring.

    ``arm``: None (the paper's arm), an arm's MJCF path or an ``ArmPhysics``. ``ranges_deg`` (n, 2):
    other ranges than the arm's, e.g. a locked joint's range collapsed to its angle. ``stop_below``:
    a goal whose hand is already that close stops being refined (its distance is then only known to
    be <= ``stop_below``: enough to tell reachable goals, and 100,000 goals take seconds).

    Parameters
    ----------
    goals : ArrayLike
        Goals (k, d) in hand coordinates (one goal (d,) is one row).
    arm : ArmLike, optional
        An MJCF path, an ``ArmSpec`` or an ``ArmPhysics``; None: the paper's arm.
    ranges_deg : ArrayLike, optional
        Joint ranges (n, 2) in degrees; None: the arm's.
    n_candidates : int, default 16
        Pool postures refined per goal.
    iterations : int, default 60
        Levenberg-Marquardt steps per goal at most.
    chunk : int, default 4096
        Goals refined at once (bounds the memory).
    stop_below : float, optional
        A goal this close stops being refined; None: every goal runs all iterations.

    Returns
    -------
    postures : numpy.ndarray
        (k, n) degrees, inside the ranges.
    distances : numpy.ndarray
        (k,) hand-goal distances at those postures.

    Raises
    ------
    ValueError
        Goals that do not make rows of d coordinates.
    TypeError
        An ``arm`` of another type.
    FileNotFoundError
        No MJCF file at ``arm``.
    ArmFileError
        An MJCF file whose arm cannot be read (a ValueError).
    """
    key = _arm_key(arm)
    kin = _kinematics(key)
    ranges = np.ascontiguousarray(kin.ranges_deg if ranges_deg is None else ranges_deg, dtype=float)
    goals = np.asarray(goals, dtype=float).reshape(-1, kin.dims)
    grid, tree = _pool(key, ranges.tobytes())
    k = min(n_candidates, len(grid))
    n, dims = ranges.shape[0], kin.dims
    lo, hi = np.radians(ranges).T
    stop = -1.0 if stop_below is None else float(stop_below) ** 2
    out_q = np.empty((len(goals), n))
    out_d = np.empty(len(goals))
    for start in range(0, len(goals), chunk):
        g = goals[start:start + chunk]
        _, idx = tree.query(g, k=k)
        q = np.radians(grid[np.asarray(idx).reshape(len(g), k)])          # (goals, k, n)
        target = np.broadcast_to(g[:, None, :], q.shape[:2] + (dims,))
        e = target - kin.hands(np.degrees(q).reshape(-1, n)).reshape(q.shape[:2] + (dims,))
        cost = np.sum(e * e, axis=2)
        lam = np.full(cost.shape, 1e-3)  # damping per candidate: small = Gauss-Newton, large = gradient
        best = cost.min(axis=1)
        active = np.flatnonzero(best > stop)
        for _ in range(iterations):
            if not active.size:
                break
            qa, ea, ca, la, ta = q[active], e[active], cost[active], lam[active], target[active]
            shape = qa.shape
            qf, ef = qa.reshape(-1, n), ea.reshape(-1, dims)
            J = kin.jacobians(np.degrees(qf))
            grad = np.einsum("kij,ki->kj", J, ef)  # joint direction that reduces the error
            pressed = ((qf <= lo) & (grad < 0)) | ((qf >= hi) & (grad > 0))
            J = J * ~pressed[:, None, :]
            A = J @ np.swapaxes(J, 1, 2) + la.reshape(-1)[:, None, None] * np.eye(dims)
            step = np.einsum("kji,kj->ki", J, np.linalg.solve(A, ef[..., None])[..., 0])
            q_new = np.clip(qf + step, lo, hi).reshape(shape)
            e_new = ta - kin.hands(np.degrees(q_new).reshape(-1, n)).reshape(ta.shape)
            c_new = np.sum(e_new * e_new, axis=2)
            better = c_new < ca
            qa[better], ea[better], ca[better] = q_new[better], e_new[better], c_new[better]
            la = np.where(better, np.maximum(la * 0.3, 1e-9), np.minimum(la * 10.0, 1e6))
            q[active], e[active], cost[active], lam[active] = qa, ea, ca, la
            best[active] = ca.min(axis=1)
            active = active[best[active] > stop]
        pick = np.argmin(cost, axis=1)
        out_q[start:start + len(g)] = np.degrees(q[np.arange(len(g)), pick])
        out_d[start:start + len(g)] = np.sqrt(best)
    return out_q, out_d


def closest_posture(goal: ArrayLike, arm: ArmLike = None, ranges_deg: ArrayLike | None = None, n_candidates: int = 16,
                    iterations: int = 60) -> tuple[np.ndarray, float]:
    """``closest_postures`` for one goal (d,): (posture_deg (n,), distance).

    Parameters
    ----------
    goal : ArrayLike
        One goal (d,) in hand coordinates.
    arm : ArmLike, optional
        An MJCF path, an ``ArmSpec`` or an ``ArmPhysics``; None: the paper's arm.
    ranges_deg : ArrayLike, optional
        Joint ranges (n, 2) in degrees; None: the arm's.
    n_candidates : int, default 16
        Pool postures refined.
    iterations : int, default 60
        Levenberg-Marquardt steps at most.

    Returns
    -------
    posture_deg : numpy.ndarray
        (n,) degrees, inside the ranges.
    distance : float
        The hand-goal distance there.

    Raises
    ------
    ValueError
        ``goal`` is not d finite numbers.
    TypeError
        An ``arm`` of another type.
    FileNotFoundError
        No MJCF file at ``arm``.
    ArmFileError
        An MJCF file whose arm cannot be read (a ValueError).
    """
    kin = _kinematics(_arm_key(arm))
    goal = finite_vector(goal, kin.dims, "goal")
    q, dist = closest_postures(goal[None], arm, ranges_deg, n_candidates, iterations)
    return q[0], float(dist[0])
