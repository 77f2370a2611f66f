"""The three-joint planar arm of the paper (section 4, footnote 3; SPEC section 3) on MuJoCo.

One module for the arm itself:

- constants (limb lengths, joint names and ranges) and the MJCF model ``models/planar_arm.xml``;
- ``ArmPhysics``: a dm_control ``Physics`` with named accessors (posture in degrees, hand, target,
  hand Jacobian);
- the analytic kinematics of SPEC section 3, used to check the model and to test goals for
  reachability;
- posture utilities (normalising, shrinking the ranges by a border, validating);
- ``Plant``, the thing the learner and the controllers act on, and ``sample_training_data``.

Units: postures and joint changes in DEGREES everywhere in this API (the paper's unit); MuJoCo keeps
radians internally. Jacobians are per RADIAN (``hand_jacobian``, ``analytic_jacobian``), which is what
``control.inverse`` expects. Hand positions are always read from MuJoCo's ``hand`` site; the formula is
there to check the model, not to replace it.
"""

from __future__ import annotations

import functools
import math
import os
from importlib import resources
from pathlib import Path

import mujoco
import numpy as np
from dm_control import mujoco as dm_mujoco

from tasks.modes import PLANT_MODES

__all__ = [
    "LIMB_LENGTHS",
    "REACH",
    "JOINT_NAMES",
    "JOINT_RANGES_DEG",
    "MAX_TRAINING_CHANGE_DEG",
    "MODEL_PATH",
    "ArmPhysics",
    "load_physics",
    "forward_kinematics",
    "analytic_jacobian",
    "joint_positions",
    "model_path",
    "hand_positions",
    "closest_posture",
    "normalise_posture",
    "denormalise_posture",
    "shrink_ranges",
    "validate_posture",
    "finite_vector",
    "PLANT_MODES",
    "Plant",
    "sample_training_data",
]


def _frozen(a) -> np.ndarray:
    a = np.array(a, dtype=float)
    a.setflags(write=False)
    return a


#: Upper arm, forearm, hand limb (arm units).
LIMB_LENGTHS = _frozen([1.4, 1.4, 0.8])
#: Distance from the base to the hand with the arm stretched.
REACH = float(LIMB_LENGTHS.sum())
JOINT_NAMES = ("shoulder", "elbow", "wrist")
#: (3, 2): low and high end of each joint's range in degrees, in JOINT_NAMES order.
JOINT_RANGES_DEG = _frozen([[-60.0, 150.0], [0.0, 150.0], [-10.0, 150.0]])
#: Training samples move one joint by U(-0.18, 0.18) degrees (paper footnote 3).
MAX_TRAINING_CHANGE_DEG = 0.18



def model_path(name: str = "planar_arm.xml") -> Path:
    """Where a shipped MJCF model is: ``models/<name>`` of the checkout, installed as the package
    data ``tasks.models`` (so it is found the same way in a wheel, an editable install or a checkout)."""
    return Path(os.fspath(resources.files("tasks.models").joinpath(name)))


#: The paper's arm.
MODEL_PATH = model_path()

HAND_SITE = "hand"
TARGET_SITE = "target"
TARGET_BODY = "target"

#: Dynamic mode: the servos have settled within this many degrees of the command (and move less than
#: that per check interval), checked every SETTLE_CHECK_EVERY physics steps (2 ms each), for at most
#: MAX_SETTLE_STEPS steps (4 s) per control step.
SETTLE_TOL_DEG = 1e-3
SETTLE_CHECK_EVERY = 10
MAX_SETTLE_STEPS = 2000

#: Positions may sit this far outside a joint range (floating-point round trips) and still count as inside.
_RANGE_SLACK_DEG = 1e-9


# --------------------------------------------------------------------------------------------------
# posture utilities


def shrink_ranges(border: float, ranges=JOINT_RANGES_DEG) -> np.ndarray:
    """Ranges with ``border`` (a fraction of each range) cut off at both ends: the paper's train/test border."""
    border = float(border)
    if not 0.0 <= border < 0.5:
        raise ValueError(f"border must be a fraction in [0, 0.5), got {border}")
    r = np.asarray(ranges, dtype=float)
    width = r[:, 1] - r[:, 0]
    return np.stack([r[:, 0] + border * width, r[:, 1] - border * width], axis=1)


def normalise_posture(posture_deg, ranges=JOINT_RANGES_DEG) -> np.ndarray:
    """Posture(s) (..., 3) in degrees mapped to [0, 1]^3 over the joint ranges: XCSF's condition input."""
    r = np.asarray(ranges, dtype=float)
    return (np.asarray(posture_deg, dtype=float) - r[:, 0]) / (r[:, 1] - r[:, 0])


def denormalise_posture(unit, ranges=JOINT_RANGES_DEG) -> np.ndarray:
    """Inverse of ``normalise_posture``."""
    r = np.asarray(ranges, dtype=float)
    return r[:, 0] + np.asarray(unit, dtype=float) * (r[:, 1] - r[:, 0])


def validate_posture(posture_deg, ranges=JOINT_RANGES_DEG, name: str = "posture") -> np.ndarray:
    """Returns the posture as a float array (3,) in degrees, or raises ValueError saying what is wrong.

    Values within 1e-9 degrees outside a range (round-off) are clipped onto it rather than refused.
    """
    try:
        p = np.asarray(posture_deg, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be 3 numbers (shoulder, elbow, wrist in degrees), got {posture_deg!r}") from None
    if p.shape != (3,):
        raise ValueError(f"{name} must have shape (3,) (shoulder, elbow, wrist in degrees), got shape {p.shape}")
    r = np.asarray(ranges, dtype=float)
    for joint, value, (lo, hi) in zip(JOINT_NAMES, p, r):
        if not np.isfinite(value):
            raise ValueError(f"{name}: {joint} angle is {value}, not a finite number")
        if not lo - _RANGE_SLACK_DEG <= value <= hi + _RANGE_SLACK_DEG:
            raise ValueError(f"{name}: {joint} angle {value:g} degrees is outside its range [{lo:g}, {hi:g}]")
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


# --------------------------------------------------------------------------------------------------
# analytic kinematics (SPEC section 3), to check the model against


def forward_kinematics(posture_deg) -> np.ndarray:
    """Hand position(s): (..., 3) postures in degrees -> (..., 2) xy. The formula of SPEC section 3."""
    phi = np.cumsum(np.radians(np.asarray(posture_deg, dtype=float)), axis=-1)
    return np.stack([np.cos(phi) @ LIMB_LENGTHS, np.sin(phi) @ LIMB_LENGTHS], axis=-1)


def analytic_jacobian(posture_deg) -> np.ndarray:
    """d hand / d joint angle, per RADIAN: (..., 3) postures in degrees -> (..., 2, 3).

    Joint j turns every limb from j outwards, so column j sums those limbs' contributions.
    """
    phi = np.cumsum(np.radians(np.asarray(posture_deg, dtype=float)), axis=-1)
    dx = -LIMB_LENGTHS * np.sin(phi)  # each limb's x-velocity per radian of its absolute angle
    dy = LIMB_LENGTHS * np.cos(phi)
    # suffix sums: column j = sum over limbs k >= j
    jx = np.flip(np.cumsum(np.flip(dx, -1), -1), -1)
    jy = np.flip(np.cumsum(np.flip(dy, -1), -1), -1)
    return np.stack([jx, jy], axis=-2)


def joint_positions(posture_deg) -> np.ndarray:
    """(..., 3) postures in degrees -> (..., 4, 2): base, elbow, wrist, hand (the same numbers as
    MuJoCo's bodies, tested), for drawing the arm."""
    phi = np.cumsum(np.radians(np.asarray(posture_deg, dtype=float)), axis=-1)
    seg = np.stack([np.cos(phi), np.sin(phi)], axis=-1) * LIMB_LENGTHS[:, None]
    pts = np.cumsum(seg, axis=-2)
    zero = np.zeros(pts.shape[:-2] + (1, 2))
    return np.concatenate([zero, pts], axis=-2)


# --------------------------------------------------------------------------------------------------
# the MuJoCo model


class ArmPhysics(dm_mujoco.Physics):
    """dm_control Physics of the arm, with accessors in the paper's units (degrees, arm units).

    ``move`` is the one definition of a control step in both plant modes (``PLANT_MODES``):

    - ``'kinematic'``: the wanted posture (current + change, clipped to the joint ranges) is set
      directly, as in the paper's simulation, and only kinematics is computed;
    - ``'dynamic'``: the wanted posture goes to the position servos and the arm is simulated until it
      has settled (within ``SETTLE_TOL_DEG`` of the command and moving less than that per check
      interval of ``SETTLE_CHECK_EVERY`` physics steps) or for at most ``MAX_SETTLE_STEPS`` steps.

    ``moved_by_task``: when True (the reaching task sets it: its ``before_step`` calls ``move``),
    ``step`` does not simulate; it only advances the clock and updates positions. When False
    (default), ``step`` simulates the position servos as usual.
    """

    moved_by_task = False
    _views = None  # (MjData, qpos view, hand view, low, high) for the kinematic step

    def _reload_from_data(self, data):
        super()._reload_from_data(data)
        m = self.model.ptr

        def find(kind, name):
            i = mujoco.mj_name2id(m, getattr(mujoco.mjtObj, f"mjOBJ_{kind.upper()}"), name)
            if i < 0:
                raise ValueError(f"the model has no {kind} named {name!r}")
            return i

        self._joint_ids = np.array([find("joint", n) for n in JOINT_NAMES])
        if np.any(m.jnt_type[self._joint_ids] != mujoco.mjtJoint.mjJNT_HINGE):
            raise ValueError(f"joints {JOINT_NAMES} must all be hinges")
        self._qadr = m.jnt_qposadr[self._joint_ids].copy()
        self._dofadr = m.jnt_dofadr[self._joint_ids].copy()
        # the position servo driving each joint, in JOINT_NAMES order
        by_joint = {int(m.actuator_trnid[a, 0]): a for a in range(m.nu)
                    if m.actuator_trntype[a] == mujoco.mjtTrn.mjTRN_JOINT}
        missing = [n for n, j in zip(JOINT_NAMES, self._joint_ids) if j not in by_joint]
        if missing:
            raise ValueError(f"no actuator drives joint(s) {missing}")
        self._actuator_ids = np.array([by_joint[j] for j in self._joint_ids])
        self._hand_id = find("site", HAND_SITE)
        self._target_id = find("site", TARGET_SITE)
        self._mocap_id = int(m.body_mocapid[find("body", TARGET_BODY)])
        if self._mocap_id < 0:
            raise ValueError(f"body {TARGET_BODY!r} must be a mocap body")

    # -- state
    def posture(self) -> np.ndarray:
        """Joint angles (shoulder, elbow, wrist) in degrees, shape (3,)."""
        return np.degrees(self.data.qpos[self._qadr])

    def set_posture(self, posture_deg) -> None:
        """Puts the arm at rest at a posture (degrees), the servos holding it, and updates positions."""
        q = np.radians(validate_posture(posture_deg, self.joint_ranges_deg()))
        self.data.qpos[self._qadr] = q
        self.data.qvel[self._dofadr] = 0.0
        self.data.ctrl[self._actuator_ids] = q
        self.forward()

    def command_posture(self, posture_deg) -> None:
        """Sets the position servos' set points (degrees); the arm moves there when simulated."""
        q = np.radians(validate_posture(posture_deg, self.joint_ranges_deg()))
        self.data.ctrl[self._actuator_ids] = q

    def hand_position(self) -> np.ndarray:
        """xy of the ``hand`` site, shape (2,)."""
        return self.data.site_xpos[self._hand_id, :2].copy()

    def target_position(self) -> np.ndarray:
        """xy of the ``target`` site, shape (2,)."""
        return self.data.site_xpos[self._target_id, :2].copy()

    def set_target(self, xy) -> None:
        """Moves the goal marker to xy and updates positions."""
        xy = finite_vector(xy, 2, "target")
        self.data.mocap_pos[self._mocap_id, :2] = xy
        mujoco.mj_kinematics(self.model.ptr, self.data.ptr)

    def hand_to_target(self) -> np.ndarray:
        """target - hand, shape (2,)."""
        return self.target_position() - self.hand_position()

    def hand_jacobian(self) -> np.ndarray:
        """(2, 3) d hand xy / d (shoulder, elbow, wrist), per RADIAN, at the current posture (mj_jacSite)."""
        m, d = self.model.ptr, self.data.ptr
        mujoco.mj_kinematics(m, d)
        mujoco.mj_comPos(m, d)
        jacp = np.zeros((3, m.nv))
        mujoco.mj_jacSite(m, d, jacp, None, self._hand_id)
        return jacp[:2, self._dofadr]

    def joint_ranges_deg(self) -> np.ndarray:
        """(3, 2) joint ranges in degrees, read from the model."""
        return np.degrees(self.model.jnt_range[self._joint_ids])

    def _fast_views(self):
        """Views into MjData for tight loops: (the 3 joint angles in qpos, the hand site's xy).

        Writing to / reading from them skips the per-call indexing cost (about 2x faster loops).
        """
        q0 = int(self._qadr[0])
        if not np.array_equal(self._qadr, np.arange(q0, q0 + 3)):
            raise ValueError("the arm's joints must be consecutive in qpos")
        return self.data.ptr.qpos[q0:q0 + 3], self.data.ptr.site_xpos[self._hand_id, :2]

    def step(self, nstep: int = 1) -> None:
        if not self.moved_by_task:
            super().step(nstep)
            return
        self.data.time += nstep * self.model.opt.timestep
        mujoco.mj_kinematics(self.model.ptr, self.data.ptr)

    # -- the control step
    def move(self, joint_change_deg, plant_mode: str) -> int:
        """One control step by ``joint_change_deg`` (3,) in ``plant_mode`` (see the class docstring);
        returns the physics steps it simulated (0 when kinematic)."""
        if plant_mode == "kinematic":
            self._place(joint_change_deg)
            return 0
        if plant_mode != "dynamic":
            raise ValueError(f"plant mode must be one of {PLANT_MODES}, got {plant_mode!r}")
        ranges = self.joint_ranges_deg()
        self.command_posture(np.clip(self.posture() + joint_change_deg, ranges[:, 0], ranges[:, 1]))
        return self._settle()

    def _place(self, change_deg) -> None:
        """Kinematic step: what ``set_posture`` does for the clipped posture, minus its checks (the
        clip keeps it inside the ranges) and with ``mj_kinematics`` instead of a full ``mj_forward``
        (positions are all the hand needs), through views into MjData that are set up once per
        MjData: a reaching step costs a few microseconds instead of 30."""
        d = self.data.ptr
        if self._views is None or self._views[0] is not d:
            ranges = self.joint_ranges_deg()
            qpos, hand = self._fast_views()
            self._views = (d, qpos, hand, ranges[:, 0].copy(), ranges[:, 1].copy())
        _, qpos, hand, lo, hi = self._views
        q = np.radians(np.minimum(np.maximum(np.degrees(qpos) + change_deg, lo), hi))
        qpos[:] = q
        d.qvel[self._dofadr] = 0.0
        d.ctrl[self._actuator_ids] = q
        mujoco.mj_kinematics(self.model.ptr, d)

    def place_many(self, postures_deg, joint_changes_deg):
        """The kinematic step from each of n postures (n, 3) by its change (n, 3), one after the other;
        returns (postures (n, 3), hands (n, 2)). Each row is what ``move(change, 'kinematic')`` gives
        from that posture, to the last bit (the physics is left at the last one). For episodes run
        side by side (``tasks.closed_loop``)."""
        m, d = self.model.ptr, self.data.ptr
        qpos, hand = self._fast_views()
        ranges = self.joint_ranges_deg()
        Q = np.radians(np.minimum(np.maximum(postures_deg + joint_changes_deg, ranges[:, 0]), ranges[:, 1]))
        hands = np.empty((len(Q), 2))
        for a, q in enumerate(Q):
            qpos[:] = q
            mujoco.mj_kinematics(m, d)
            hands[a] = hand
        if len(Q):
            d.qvel[self._dofadr] = 0.0
            d.ctrl[self._actuator_ids] = Q[-1]
        return np.degrees(Q), hands

    def _settle(self) -> int:
        m, d = self.model.ptr, self.data.ptr
        qadr, dofadr, act = self._qadr, self._dofadr, self._actuator_ids
        tol = np.radians(SETTLE_TOL_DEG)
        max_speed = tol / (SETTLE_CHECK_EVERY * m.opt.timestep)
        steps = 0
        while steps < MAX_SETTLE_STEPS:
            n = min(SETTLE_CHECK_EVERY, MAX_SETTLE_STEPS - steps)
            mujoco.mj_step(m, d, n)
            steps += n
            if (np.max(np.abs(d.qpos[qadr] - d.ctrl[act])) < tol
                    and np.max(np.abs(d.qvel[dofadr])) < max_speed):
                break
        mujoco.mj_forward(m, d)  # site positions for the qpos mj_step ended on
        return steps


def load_physics(path=MODEL_PATH) -> ArmPhysics:
    """Loads the arm's MJCF. A missing file -> FileNotFoundError; one that is not a usable arm -> ValueError."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"arm model not found: {path}")
    try:
        return ArmPhysics.from_xml_path(str(path))
    except Exception as e:  # noqa: BLE001 - MuJoCo's parse/compile errors and missing names alike
        msg = str(e).strip() or type(e).__name__
        raise ValueError(f"cannot load the arm model {path}: {msg}") from None


@functools.lru_cache(maxsize=1)
def _utility_physics() -> ArmPhysics:
    """A private physics for batch computations (hand_positions), so no caller's state is disturbed."""
    return load_physics()


def hand_positions(postures_deg, physics: ArmPhysics | None = None) -> np.ndarray:
    """MuJoCo's hand positions (n, 2) for postures (n, 3) in degrees (kinematics only).

    With ``physics`` given, its state is restored afterwards.
    """
    physics = physics if physics is not None else _utility_physics()
    postures = np.asarray(postures_deg, dtype=float).reshape(-1, 3)
    ranges = physics.joint_ranges_deg()
    for i, p in enumerate(postures):
        validate_posture(p, ranges, name=f"posture {i}")
    m, d = physics.model.ptr, physics.data.ptr
    saved = d.qpos.copy()
    qpos, hand = physics._fast_views()
    out = np.empty((len(postures), 2))
    for i, q in enumerate(np.radians(postures)):
        qpos[:] = q
        mujoco.mj_kinematics(m, d)
        out[i] = hand
    qpos[:] = saved
    mujoco.mj_kinematics(m, d)
    return out


# --------------------------------------------------------------------------------------------------
# reachability


_GRID_STEP_DEG = 5.0  # coarse posture grid; at most 2.5 degrees per joint from any posture


@functools.lru_cache(maxsize=1)
def _posture_grid():
    axes = [np.linspace(lo, hi, int(np.ceil((hi - lo) / _GRID_STEP_DEG)) + 1) for lo, hi in JOINT_RANGES_DEG]
    grid = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)
    return grid, forward_kinematics(grid)


def closest_posture(goal_xy, n_candidates: int = 16, iterations: int = 60):
    """The posture inside the joint ranges whose hand comes closest to ``goal_xy``: (posture_deg, distance).

    Why: to tell reachable goals from unreachable ones (the limits leave holes in the 3.6 disc, e.g. near
    the base and behind the shoulder). Method: the ``n_candidates`` nearest postures of a 5-degree grid,
    each refined by Levenberg-Marquardt on the analytic kinematics with joints clipped to their ranges
    (a joint pressed against a limit is frozen for that step; a step is kept only if it brings the hand
    closer). For reachable goals the distance comes out ~1e-12; for unreachable ones it is a local
    optimum, an upper bound on the true nearest distance.
    """
    goal = finite_vector(goal_xy, 2, "goal")
    grid, hands = _posture_grid()
    d2 = np.sum((hands - goal) ** 2, axis=1)
    k = min(n_candidates, len(grid))
    q = np.radians(grid[np.argpartition(d2, k - 1)[:k]])
    lo, hi = np.radians(JOINT_RANGES_DEG).T

    def error(q):
        e = goal - forward_kinematics(np.degrees(q))
        return e, np.sum(e * e, axis=1)

    e, cost = error(q)
    lam = np.full(k, 1e-3)  # LM damping per candidate: small = Gauss-Newton, large = short gradient step
    for _ in range(iterations):
        J = analytic_jacobian(np.degrees(q))  # (k, 2, 3)
        grad = np.einsum("kij,ki->kj", J, e)  # joint direction that reduces the error
        pressed = ((q <= lo) & (grad < 0)) | ((q >= hi) & (grad > 0))
        J = J * ~pressed[:, None, :]
        A = J @ np.swapaxes(J, 1, 2) + lam[:, None, None] * np.eye(2)
        step = np.einsum("kji,kj->ki", J, np.linalg.solve(A, e[..., None])[..., 0])
        q_new = np.clip(q + step, lo, hi)
        e_new, cost_new = error(q_new)
        better = cost_new < cost
        q[better], e[better], cost[better] = q_new[better], e_new[better], cost_new[better]
        lam = np.where(better, np.maximum(lam * 0.3, 1e-9), np.minimum(lam * 10.0, 1e6))
    best = int(np.argmin(cost))
    return np.degrees(q[best]), float(np.sqrt(cost[best]))


# --------------------------------------------------------------------------------------------------
# the plant


class Plant:
    """What the learner and the controllers act on: joint changes (degrees) in, posture and hand out.

    A control step is ``ArmPhysics.move`` in ``mode`` ('kinematic' or 'dynamic'), so the plant and
    the reaching task (``tasks.reaching.ReachTask``) mean the same thing by it. Hand positions are
    always MuJoCo's ``hand`` site. The plant starts wherever ``physics`` is (a fresh model: all
    joints at 0).
    """

    def __init__(self, mode: str = "kinematic", physics: ArmPhysics | None = None):
        if mode not in PLANT_MODES:
            raise ValueError(f"plant mode must be one of {PLANT_MODES}, got {mode!r}")
        self.mode = mode
        self.physics = physics if physics is not None else load_physics()
        self.last_settle_steps = 0  # physics steps the last dynamic step took
        self.ranges_deg = self.physics.joint_ranges_deg()

    def posture(self) -> np.ndarray:
        return self.physics.posture()

    def hand_position(self) -> np.ndarray:
        return self.physics.hand_position()

    def reset(self, posture_deg):
        """Puts the arm at rest at ``posture_deg``; returns (posture_deg, hand_xy)."""
        self.physics.set_posture(posture_deg)
        return self.posture(), self.hand_position()

    def step(self, joint_change_deg):
        """Moves by ``joint_change_deg`` (3,), clipped to the ranges; returns (posture_deg, hand_xy) reached."""
        change = finite_vector(joint_change_deg, 3, "joint_change_deg")
        self.last_settle_steps = self.physics.move(change, self.mode)
        return self.posture(), self.hand_position()

    def step_many(self, postures_deg, joint_changes_deg):
        """Kinematic mode only: ``ArmPhysics.place_many`` (each row what ``step`` gives from that
        posture) after checking the shapes and values."""
        if self.mode != "kinematic":
            raise ValueError("step_many needs a kinematic plant (a dynamic arm has a state beyond its posture)")
        P = np.asarray(postures_deg, dtype=float)
        U = np.asarray(joint_changes_deg, dtype=float)
        if P.ndim != 2 or P.shape[1] != 3 or U.shape != P.shape:
            raise ValueError(f"postures_deg and joint_changes_deg must both have shape (n, 3), got {P.shape} and {U.shape}")
        if not (np.isfinite(P).all() and np.isfinite(U).all()):
            raise ValueError("postures_deg and joint_changes_deg must be finite")
        return self.physics.place_many(P, U)


def sample_training_data(n: int, train_border: float, rng: np.random.Generator,
                         max_change_deg: float = MAX_TRAINING_CHANGE_DEG, plant: Plant | None = None):
    """n training samples of SPEC section 3: (context (n,3), joint_change_deg (n,3), hand_change (n,2)).

    - posture uniform inside the ranges shrunk by ``train_border`` (fraction of each range, each side);
      ``context`` is that posture normalised to [0, 1]^3 over the full ranges (``normalise_posture``);
    - one joint picked at random moved by U(-max_change_deg, max_change_deg) degrees, the others 0;
      the change returned is the one actually made: clipped at a joint limit (only possible with
      border 0), and with a dynamic plant the posture actually reached minus the start (so there the
      other joints may show tiny coupled movements);
    - ``hand_change`` = hand after - hand before, read from MuJoCo's hand site.

    The plant (by default a kinematic one on a private, cached model) is put back in its state afterwards. The kinematic
    path reuses one MjData and runs only mj_kinematics; same ``rng`` seed, same arrays.
    """
    if not isinstance(rng, np.random.Generator):
        raise TypeError(f"rng must be a numpy Generator (np.random.default_rng(seed)), got {type(rng).__name__}")
    n = int(n)
    if n < 0:
        raise ValueError(f"n must be >= 0, got {n}")
    if not 0.0 < max_change_deg:
        raise ValueError(f"max_change_deg must be positive, got {max_change_deg}")
    plant = plant if plant is not None else Plant("kinematic", physics=_utility_physics())
    ranges = plant.ranges_deg
    lo, hi = shrink_ranges(train_border, ranges).T
    start = rng.uniform(lo, hi, size=(n, 3))
    joint = rng.integers(0, 3, size=n)
    amount = rng.uniform(-max_change_deg, max_change_deg, size=n)
    change = np.zeros((n, 3))
    change[np.arange(n), joint] = amount
    change = np.clip(start + change, ranges[:, 0], ranges[:, 1]) - start  # exact zeros stay zeros

    physics = plant.physics
    m, d = physics.model.ptr, physics.data.ptr
    saved = (d.qpos.copy(), d.qvel.copy(), d.ctrl.copy(), d.time)
    if plant.mode == "kinematic":
        hand_before = np.empty((n, 2))
        hand_after = np.empty((n, 2))
        qpos, hand = physics._fast_views()
        for i, (q0, q1) in enumerate(zip(np.radians(start), np.radians(start + change))):
            qpos[:] = q0
            mujoco.mj_kinematics(m, d)
            hand_before[i] = hand
            qpos[:] = q1
            mujoco.mj_kinematics(m, d)
            hand_after[i] = hand
    else:
        hand_before = np.empty((n, 2))
        hand_after = np.empty((n, 2))
        for i in range(n):
            _, hand_before[i] = plant.reset(start[i])
            reached, hand_after[i] = plant.step(change[i])
            change[i] = reached - start[i]
    d.qpos[:], d.qvel[:], d.ctrl[:] = saved[0], saved[1], saved[2]
    d.time = saved[3]
    mujoco.mj_forward(m, d)
    return normalise_posture(start, ranges), change, hand_after - hand_before
