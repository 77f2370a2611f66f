"""The MuJoCo physics of any arm the testbed reads (``tasks.arm_spec``), and its plant.

- ``ArmPhysics``: a dm_control ``Physics`` with named accessors in the testbed's units (posture in
  degrees, hand, target, hand Jacobian) and ``move``, the one definition of a control step in every
  plant mode (``tasks.plant_modes``);
- ``load_physics`` / ``utility_physics`` (a private, cached copy for batch computations) /
  ``arm_physics`` (what an ``arm`` argument names); ``hand_positions``, MuJoCo's hand for many
  postures; ``control_ranges``, the ranges the controllers and the learned models use;
- ``TrueKinematics``: the plant's true kinematics as ``control.context.Kinematics`` (for ``oracle``'s
  planner and mink);
- ``Plant``: what the learner and the controllers act on (joint changes in, posture and hand out).

Units: postures and joint changes in DEGREES everywhere in this API (the paper's unit); MuJoCo keeps
radians internally. Jacobians are per RADIAN (``hand_jacobian``), which is what ``control.inverse``
expects. Hand positions are always read from MuJoCo's ``hand`` site.
"""

from __future__ import annotations

import functools
import os
from pathlib import Path
from typing import Sequence, Union

import mujoco
import numpy as np
from dm_control import mujoco as dm_mujoco

from tasks import paper_arm
from tasks.arm_spec import HAND_SITE, ArmSpec
from tasks.plant_modes import PLANT_MODES
from tasks.postures import finite_vector, validate_posture

__all__ = [
    "ArmPhysics",
    "ArmLike",
    "JointRefs",
    "load_physics",
    "utility_physics",
    "arm_physics",
    "hand_positions",
    "control_ranges",
    "TrueKinematics",
    "true_kinematics",
    "Plant",
]

TARGET_SITE = "target"
TARGET_BODY = "target"

#: Dynamic mode: the servos have settled within this many degrees of the command (and move less than
#: that per check interval), checked every SETTLE_CHECK_EVERY physics steps (2 ms each), for at most
#: MAX_SETTLE_STEPS steps (4 s) per control step.
SETTLE_TOL_DEG = 1e-3
SETTLE_CHECK_EVERY = 10
MAX_SETTLE_STEPS = 2000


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
        #: what the file says the arm is (joints, ranges, hand space), the convention checked
        previous = getattr(self, "spec", None)
        self.spec = ArmSpec.from_model(m, previous.path if previous is not None else "<model>")
        self._joint_ids = np.arange(m.njnt)
        self._qadr = m.jnt_qposadr.copy()
        self._dofadr = m.jnt_dofadr.copy()
        self._dims = self.spec.hand_dims
        # the position servo driving each joint, in joint order
        by_joint = {int(m.actuator_trnid[a, 0]): a for a in range(m.nu)
                    if m.actuator_trntype[a] == mujoco.mjtTrn.mjTRN_JOINT}
        missing = [n for n, j in zip(self.spec.joint_names, self._joint_ids) if j not in by_joint]
        if missing:
            raise ValueError(f"no actuator drives joint(s) {missing}")
        self._actuator_ids = np.array([by_joint[j] for j in self._joint_ids])
        self._hand_id = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, HAND_SITE)
        self._target_id = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, TARGET_SITE)
        body = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, TARGET_BODY)
        self._mocap_id = int(m.body_mocapid[body]) if body >= 0 else -1
        if self._target_id < 0 or self._mocap_id < 0:
            raise ValueError(f"the model needs a mocap body {TARGET_BODY!r} with a site {TARGET_SITE!r} (the goal "
                             f"marker the tasks move)")

    # -- state
    def posture(self) -> np.ndarray:
        """Joint angles in degrees, shape (n,) (the paper's arm: shoulder, elbow, wrist)."""
        return np.degrees(self.data.qpos[self._qadr])

    def set_posture(self, posture_deg) -> None:
        """Puts the arm at rest at a posture (degrees), the servos holding it, and updates positions."""
        q = np.radians(validate_posture(posture_deg, self.joint_ranges_deg(), joint_names=self.spec.joint_names))
        self.data.qpos[self._qadr] = q
        self.data.qvel[self._dofadr] = 0.0
        self.data.ctrl[self._actuator_ids] = q
        self.forward()

    def command_posture(self, posture_deg) -> None:
        """Sets the position servos' set points (degrees); the arm moves there when simulated."""
        q = np.radians(validate_posture(posture_deg, self.joint_ranges_deg(), joint_names=self.spec.joint_names))
        self.data.ctrl[self._actuator_ids] = q

    def hand_position(self) -> np.ndarray:
        """The ``hand`` site in the hand space, shape (d,): xy for a planar arm, xyz otherwise."""
        return self.data.site_xpos[self._hand_id, :self._dims].copy()

    def target_position(self) -> np.ndarray:
        """The ``target`` site in the hand space, shape (d,)."""
        return self.data.site_xpos[self._target_id, :self._dims].copy()

    def set_target(self, goal) -> None:
        """Moves the goal marker to ``goal`` (d,) and updates positions."""
        goal = finite_vector(goal, self._dims, "target")
        self.data.mocap_pos[self._mocap_id, :self._dims] = goal
        mujoco.mj_kinematics(self.model.ptr, self.data.ptr)

    def hand_to_target(self) -> np.ndarray:
        """target - hand, shape (d,)."""
        return self.target_position() - self.hand_position()

    def hand_jacobian(self) -> np.ndarray:
        """(d, n) d hand / d joint angles, per RADIAN, at the current posture (mj_jacSite)."""
        m, d = self.model.ptr, self.data.ptr
        mujoco.mj_kinematics(m, d)
        mujoco.mj_comPos(m, d)
        jacp = np.zeros((3, m.nv))
        mujoco.mj_jacSite(m, d, jacp, None, self._hand_id)
        return jacp[:self._dims, self._dofadr]

    def joint_ranges_deg(self) -> np.ndarray:
        """(n, 2) joint ranges in degrees, read from the model."""
        return np.degrees(self.model.jnt_range[self._joint_ids])

    def _fast_views(self):
        """Views into MjData for tight loops: (the n joint angles in qpos, the hand site in the hand space).

        Writing to / reading from them skips the per-call indexing cost (about 2x faster loops).
        """
        q0, n = int(self._qadr[0]), len(self._qadr)
        if not np.array_equal(self._qadr, np.arange(q0, q0 + n)):
            raise ValueError("the arm's joints must be consecutive in qpos")
        return self.data.ptr.qpos[q0:q0 + n], self.data.ptr.site_xpos[self._hand_id, :self._dims]

    def step(self, nstep: int = 1) -> None:
        if not self.moved_by_task:
            super().step(nstep)
            return
        self.data.time += nstep * self.model.opt.timestep
        mujoco.mj_kinematics(self.model.ptr, self.data.ptr)

    # -- the control step
    def move(self, joint_change_deg, plant_mode: str) -> int:
        """One control step by ``joint_change_deg`` (n,) in ``plant_mode`` (see the class docstring);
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
        """The kinematic step from each of k postures (k, n) by its change (k, n), one after the other;
        returns (postures (k, n), hands (k, d)). Each row is what ``move(change, 'kinematic')`` gives
        from that posture, to the last bit (the physics is left at the last one). For episodes run
        side by side (``tasks.closed_loop``)."""
        m, d = self.model.ptr, self.data.ptr
        qpos, hand = self._fast_views()
        ranges = self.joint_ranges_deg()
        Q = np.radians(np.minimum(np.maximum(postures_deg + joint_changes_deg, ranges[:, 0]), ranges[:, 1]))
        hands = np.empty((len(Q), self._dims))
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


def load_physics(path=paper_arm.MODEL_PATH) -> ArmPhysics:
    """Loads the arm's MJCF. A missing file -> FileNotFoundError; one that is not a usable arm -> ValueError."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"arm model not found: {path}")
    spec = ArmSpec.from_mjcf(path)  # the convention checked, the file named in the message
    try:
        physics = ArmPhysics.from_xml_path(str(path))
    except Exception as e:  # noqa: BLE001 - MuJoCo's parse/compile errors and missing names alike
        msg = str(e).strip() or type(e).__name__
        raise ValueError(f"cannot load the arm model {path}: {msg}") from None
    physics.spec = spec
    return physics


def utility_physics(path=None) -> ArmPhysics:
    """A private physics of the arm at ``path`` (default: the paper's), one per file, cached: for
    batch computations (hand positions, training samples) that must not disturb a caller's state."""
    return _utility_physics(str(Path(paper_arm.MODEL_PATH if path is None else path).resolve()))


@functools.lru_cache(maxsize=8)
def _utility_physics(resolved: str) -> ArmPhysics:
    return load_physics(resolved)


def true_kinematics(path=None) -> "TrueKinematics":
    """The true kinematics of the arm at ``path`` (default: the paper's) on its private physics
    (``utility_physics``), one per file, cached (a planner keeps its graph of them)."""
    return _true_kinematics(str(Path(paper_arm.MODEL_PATH if path is None else path).resolve()))


@functools.lru_cache(maxsize=8)
def _true_kinematics(resolved: str) -> "TrueKinematics":
    return TrueKinematics(_utility_physics(resolved))


def control_ranges(physics: ArmPhysics) -> np.ndarray:
    """The joint ranges (n, 2), degrees, that the controllers and the forward model use: the paper's
    constants ``paper_arm.JOINT_RANGES_DEG`` for its arm (SPEC's numbers exactly; the model's own come back
    from radians a few ulps off), the model's own for any other arm."""
    return paper_arm.JOINT_RANGES_DEG if paper_arm.is_paper_arm(physics.spec) else physics.joint_ranges_deg()


#: What an ``arm`` argument may be: None (the paper's arm), an MJCF path, or a loaded ArmPhysics.
ArmLike = Union[str, os.PathLike, "ArmPhysics", None]
#: Joints named by name or index (e.g. ``locked_joints``).
JointRefs = Sequence[Union[int, str]]


def arm_physics(arm: ArmLike = None) -> ArmPhysics:
    """The physics an ``arm`` argument names: an ``ArmPhysics`` as it is; an MJCF path, or None for
    the paper's arm, its cached private physics (``utility_physics``)."""
    if isinstance(arm, ArmPhysics):
        return arm
    if arm is not None and not isinstance(arm, (str, os.PathLike)):
        raise TypeError(f"arm must be None (the paper's arm), an MJCF path or an ArmPhysics, got "
                        f"{type(arm).__name__}")
    return utility_physics(arm)


def hand_positions(postures_deg, physics: ArmPhysics | None = None) -> np.ndarray:
    """MuJoCo's hand positions (k, d) for postures (k, n) in degrees (kinematics only); by default
    the paper's arm. With ``physics`` given, its state is restored afterwards.
    """
    physics = physics if physics is not None else utility_physics()
    ranges = physics.joint_ranges_deg()
    postures = np.asarray(postures_deg, dtype=float).reshape(-1, len(ranges))
    for i, p in enumerate(postures):
        validate_posture(p, ranges, name=f"posture {i}", joint_names=physics.spec.joint_names)
    m, d = physics.model.ptr, physics.data.ptr
    saved = d.qpos.copy()
    qpos, hand = physics._fast_views()
    out = np.empty((len(postures), physics.spec.hand_dims))
    for i, q in enumerate(np.radians(postures)):
        qpos[:] = q
        mujoco.mj_kinematics(m, d)
        out[i] = hand
    qpos[:] = saved
    mujoco.mj_kinematics(m, d)
    return out


class TrueKinematics:
    """The plant's true kinematics (``control.context.Kinematics``) on a physics of its own, so that
    asking never disturbs an episode: MuJoCo's hand and hand Jacobian at any posture. ``physics``
    is that physics (mink builds its IK from its model)."""

    def __init__(self, physics: ArmPhysics):
        self.physics = physics
        self._ranges = control_ranges(physics)

    def hands(self, postures_deg) -> np.ndarray:
        """MuJoCo's hand positions (k, d) at postures (k, n), degrees (``hand_positions``)."""
        return hand_positions(postures_deg, self.physics)

    def hand(self, posture_deg) -> np.ndarray:
        """The hand (d,) at a posture (n,), degrees."""
        return self.hands(np.asarray(posture_deg, dtype=float)[None])[0]

    def jacobian(self, posture_deg) -> np.ndarray:
        """(d, n) d hand / d joint angles per RADIAN at a posture in degrees (clipped onto the
        ranges the controllers use, ``control_ranges``)."""
        self.physics.set_posture(np.clip(posture_deg, self._ranges[:, 0], self._ranges[:, 1]))
        return self.physics.hand_jacobian()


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
        """Moves by ``joint_change_deg`` (n,), clipped to the ranges; returns (posture_deg, hand) reached."""
        change = finite_vector(joint_change_deg, len(self.ranges_deg), "joint_change_deg")
        self.last_settle_steps = self.physics.move(change, self.mode)
        return self.posture(), self.hand_position()

    def step_many(self, postures_deg, joint_changes_deg):
        """Kinematic mode only: ``ArmPhysics.place_many`` (each row what ``step`` gives from that
        posture) after checking the shapes and values."""
        if self.mode != "kinematic":
            raise ValueError("step_many needs a kinematic plant (a dynamic arm has a state beyond its posture)")
        P = np.asarray(postures_deg, dtype=float)
        U = np.asarray(joint_changes_deg, dtype=float)
        n = len(self.ranges_deg)
        if P.ndim != 2 or P.shape[1] != n or U.shape != P.shape:
            raise ValueError(f"postures_deg and joint_changes_deg must both have shape (k, {n}), got {P.shape} and "
                             f"{U.shape}")
        if not (np.isfinite(P).all() and np.isfinite(U).all()):
            raise ValueError("postures_deg and joint_changes_deg must be finite")
        return self.physics.place_many(P, U)


