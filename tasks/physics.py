"""The MuJoCo physics of any arm the testbed reads (``tasks.arm_spec``).

- ``ArmPhysics``: a dm_control ``Physics`` with named accessors in the testbed's units (posture in
  degrees, hand, target, hand Jacobian) and ``move``, the one definition of a control step in every
  plant mode (``tasks.plant_modes``);
- ``load_physics`` / ``utility_physics`` (a private, cached copy for batch computations) /
  ``arm_physics`` (what an ``arm`` argument names); ``hand_positions``, MuJoCo's hand for many
  postures; ``control_ranges``, the ranges the controllers and the learned models use;
- ``TrueKinematics``: the plant's true kinematics as ``control.context.Kinematics`` (for ``oracle``'s
  planner and mink).

What the learner and the controllers act on is ``tasks.plant.Plant``, a step of this physics.

Units: postures and joint changes in DEGREES everywhere in this API (the paper's unit); MuJoCo keeps
radians internally. Jacobians are per RADIAN (``hand_jacobian``), which is what ``control.inverse``
expects. Hand positions are always read from MuJoCo's ``hand`` site.
"""

from __future__ import annotations

import functools
import logging
import os
from pathlib import Path
from typing import Sequence, Union

import mujoco
import numpy as np
from dm_control import mujoco as dm_mujoco
from dm_control.mujoco import wrapper

from tasks import batch_kinematics, paper_arm
from tasks.arm_spec import ArmSpec
from tasks.data_views import IndexedView, ProjectedView
from tasks.drive import Drive, DriveError, ServoDrive
from tasks.loaded_arm import GOAL_MARKER, LoadedArm, load_arm
from tasks.plant_modes import DEFAULT_CONTROL_RATE_HZ, PLANT_MODES
from tasks.postures import finite_vector, validate_posture

log = logging.getLogger(__name__)

__all__ = [
    "ArmPhysics",
    "ArmLike",
    "JointRefs",
    "load_physics",
    "arm_spec",
    "utility_physics",
    "arm_physics",
    "hand_positions",
    "control_ranges",
    "TrueKinematics",
    "true_kinematics",
]

#: Dynamic mode: the servos have settled within this many degrees of the command (and move less than
#: that per check interval), checked every SETTLE_CHECK_EVERY physics steps (2 ms each on the shipped
#: arms), for at most MAX_SETTLE_STEPS steps (4 s) per control step; an arm that, slow and short of
#: the command, closes in by less than STALL_PROGRESS of the tolerance per check for STALL_CHECKS
#: checks in a row is blocked (by a contact, a joint limit) and has settled too.
SETTLE_TOL_DEG = 1e-3
SETTLE_CHECK_EVERY = 10
MAX_SETTLE_STEPS = 2000
STALL_CHECKS = 5
STALL_PROGRESS = 0.01


class ArmPhysics(dm_mujoco.Physics):
    """dm_control Physics of an arm (``tasks.arm_spec.ArmSpec``), with accessors in the testbed's
    units (degrees, the arm's hand space).

    ``move`` is the one definition of a control step in every plant mode (``PLANT_MODES``):

    - ``'kinematic'``: the wanted posture (current + change, clipped to the joint ranges) is set
      directly, as in the paper's simulation, and only kinematics is computed;
    - ``'dynamic'``: the wanted posture goes to the arm's actuators (``tasks.drive``: its position
      servos, or its motors through a PD law with gravity compensation) and the arm is simulated
      until it has settled (within ``SETTLE_TOL_DEG`` of the command and moving less than that per
      check interval of ``SETTLE_CHECK_EVERY`` physics steps) or for at most ``MAX_SETTLE_STEPS`` steps;
    - ``'continuous'``: the change is the joint-velocity command of one control period
      (``set_control_rate``): the actuators track a reference ramp for the period's physics steps
      (``tasks.drive``), and the arm ends the period wherever its dynamics took it, moving.

    The file's other degrees of freedom (fingers, objects) are put at their reference positions
    (``qpos0``) whenever the arm is set to a posture; the kinematic plant keeps them there, the
    dynamic one leaves them to the physics.

    ``moved_by_task``: when True (the reaching task sets it: its ``before_step`` calls ``move``),
    ``step`` does not simulate; it only advances the clock and updates positions. When False
    (default), ``step`` simulates as usual.
    """

    moved_by_task = False
    _views = None  # (MjData, qpos view, hand view, low, high) for the kinematic step
    #: the continuous plant's control rate (Hz) and physics steps per control period
    control_rate_hz = DEFAULT_CONTROL_RATE_HZ
    period_steps = None
    #: the continuous plant's effort since the last ``set_posture``: the integral of the squared
    #: actuator forces over time (N^2 m^2 s for torques)
    effort = 0.0
    #: the arm (and what was added to its file); None: read from the model with the defaults
    spec: ArmSpec | None = None
    loaded: LoadedArm | None = None

    @classmethod
    def of_arm(cls, loaded: LoadedArm) -> "ArmPhysics":
        """The physics of an arm as loaded (``tasks.arm_spec.load_arm``)."""
        physics = cls.__new__(cls)
        physics.spec, physics.loaded = loaded.spec, loaded
        dm_mujoco.Physics.__init__(physics, wrapper.MjData(wrapper.MjModel(loaded.model)))
        return physics

    def copy(self, share_model: bool = False, named: bool = True) -> "ArmPhysics":
        """A copy (its own MjData; the model shared with ``share_model``) of the same arm. ``named=False``
        skips dm_control's named indexing (``physics.named``, built on first use then): 10 ms of a
        copy's 11, which a fleet of episodes side by side (``tasks.fleet``) never uses."""
        new = type(self).__new__(type(self))
        new.spec, new.loaded = self.spec, self.loaded
        new._warnings_cause_exception = True
        new._reload_from_data(self.data._make_copy(share_model=share_model), named=named)
        return new

    @property
    def named(self):
        if getattr(self, "_named", None) is None:
            super()._reload_from_data(self._data)  # what dm_control sets up, named indexing included
        return self._named

    def _reload_from_data(self, data, named: bool = True):
        if named:
            super()._reload_from_data(data)
        else:  # dm_control's set-up without its named indexers: the warning arrays check_invalid_state reads
            self._data, self._named = data, None
            self._warnings = data.warning.number
            self._warnings_before = np.empty_like(self._warnings)
            self._new_warnings = np.empty(dtype=bool, shape=(len(self._warnings),))
        m = self.model.ptr
        if self.spec is None:  # a bare dm_control construction (from_xml_path): the file's defaults
            self.spec = ArmSpec.from_model(m)
        spec = self.spec
        goal = self.loaded.goal if self.loaded is not None else (GOAL_MARKER, GOAL_MARKER)
        self._joint_ids = np.array([mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, n) for n in spec.joint_names])
        self._qadr = m.jnt_qposadr[self._joint_ids].copy()
        self._dofadr = m.jnt_dofadr[self._joint_ids].copy()
        self._dims = spec.hand_dims
        self._held_qpos = np.setdiff1d(np.arange(m.nq), self._qadr)
        kind = mujoco.mjtObj.mjOBJ_SITE if spec.hand.kind == "site" else mujoco.mjtObj.mjOBJ_BODY
        self._hand_id = mujoco.mj_name2id(m, kind, spec.hand.name)
        self._target_id = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, goal[1])
        body = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, goal[0])
        self._mocap_id = int(m.body_mocapid[body]) if body >= 0 else -1
        if self._target_id < 0 or self._mocap_id < 0:
            raise ValueError(f"the model needs a mocap body {goal[0]!r} with a site {goal[1]!r} (the goal marker "
                             "the tasks move; tasks.arm_spec.load_arm adds one)")
        try:
            self.drive = Drive.of(m, spec, self._qadr, self._dofadr)
        except DriveError as e:
            self.drive, self.drive_error = None, str(e)
        self._servo_ids = self.drive.ids if isinstance(self.drive, ServoDrive) else None
        self._ranges_rad = tuple(np.radians(np.array(spec.ranges_deg, dtype=float)).T.copy())  # (low, high)
        self._timestep = float(m.opt.timestep)

    def set_control_rate(self, rate_hz: float) -> float:
        """The continuous plant's control rate: each control period is the nearest whole number of
        physics steps (at least one); returns the period it gives (s). ValueError for a rate that
        is not a positive number."""
        if not (isinstance(rate_hz, (int, float, np.floating)) and np.isfinite(rate_hz) and rate_hz > 0):
            raise ValueError(f"the control rate must be a positive number of Hz, got {rate_hz!r}")
        dt = float(self.model.opt.timestep)
        if rate_hz * dt > 1.0 + 1e-9:
            raise ValueError(f"a control rate of {rate_hz:g} Hz is faster than the arm's physics "
                             f"({self.spec.path.name}: time step {dt:g} s, at most {1.0 / dt:g} Hz)")
        self.period_steps = max(1, int(round(1.0 / (float(rate_hz) * dt))))
        actual = 1.0 / (self.period_steps * dt)
        if abs(actual - rate_hz) > 0.01 * rate_hz:
            log.warning("control rate %g Hz: %d physics steps of %g s per period make it %.4g Hz", rate_hz,
                        self.period_steps, dt, actual)
        self.control_rate_hz = float(rate_hz)
        return self.period_steps * dt

    @property
    def control_period(self) -> float:
        """Seconds per control period of the continuous plant (``set_control_rate``)."""
        if self.period_steps is None:
            self.set_control_rate(self.control_rate_hz)
        return self.period_steps * float(self.model.opt.timestep)

    def joint_speeds(self) -> np.ndarray:
        """The arm's joint speeds, degrees per second, shape (n,)."""
        return np.degrees(self.data.qvel[self._dofadr])

    def check_plant(self, plant_mode: str) -> None:
        """ValueError, before any work, where ``plant_mode`` cannot drive this arm (a simulated plant
        needs the arm's own servos or motors, ``tasks.drive``)."""
        if plant_mode not in PLANT_MODES:
            raise ValueError(f"plant mode must be one of {PLANT_MODES}, got {plant_mode!r}")
        if plant_mode != "kinematic" and self.drive is None:
            raise DriveError(f"--plant {plant_mode}: {self.drive_error}")

    # -- state
    def posture(self) -> np.ndarray:
        """Joint angles in degrees, shape (n,) (the paper's arm: shoulder, elbow, wrist)."""
        return np.degrees(self.data.qpos[self._qadr])

    def joint_angles(self) -> np.ndarray:
        """The joint angles as MuJoCo holds them, radians, shape (n,) (``posture`` in degrees)."""
        return self.data.qpos[self._qadr].copy()

    def set_posture(self, posture_deg) -> None:
        """Puts the arm at rest at a posture (degrees), its actuators holding it, the file's other
        degrees of freedom at their reference positions, and updates positions."""
        q = np.radians(validate_posture(posture_deg, self.joint_ranges_deg(), joint_names=self.spec.joint_names))
        d = self.data
        if self._held_qpos.size:
            d.qpos[self._held_qpos] = self.model.qpos0[self._held_qpos]
            d.qvel[:] = 0.0
        d.qpos[self._qadr] = q
        d.qvel[self._dofadr] = 0.0
        if self.drive is not None:
            self.drive.hold(d, q)
            self.drive.rest(d)
        self.effort = 0.0
        self.forward()

    def command_posture(self, posture_deg) -> None:
        """Gives the arm's actuators the posture to reach (degrees); the arm moves there when simulated."""
        q = np.radians(validate_posture(posture_deg, self.joint_ranges_deg(), joint_names=self.spec.joint_names))
        self.check_plant("dynamic")
        self.drive.hold(self.data, q)

    def _hand_xyz(self, d=None) -> np.ndarray:
        """The hand point's world position, a view into ``d`` (default this physics' MjData)."""
        d = self.data.ptr if d is None else d
        return d.site_xpos[self._hand_id] if self.spec.hand.kind == "site" else d.xpos[self._hand_id]

    def hand_position(self) -> np.ndarray:
        """The hand point in the hand space, shape (d,): the plane's coordinates, or xyz."""
        return self.spec.project(self._hand_xyz())

    def target_position(self) -> np.ndarray:
        """The goal marker's site in the hand space, shape (d,)."""
        return self.spec.project(self.data.ptr.site_xpos[self._target_id])

    def set_target(self, goal) -> None:
        """Moves the goal marker to ``goal`` (d,) in the hand space (out of the plane it stays where it
        is) and updates positions."""
        goal = finite_vector(goal, self._dims, "target")
        pos = self.data.mocap_pos[self._mocap_id]
        spec = self.spec
        if spec.plane_axes is not None:
            pos[list(spec.plane_axes)] = goal
        elif spec.plane_basis is not None:
            pos += spec.plane_basis.T @ (goal - spec.plane_basis @ pos)
        else:
            pos[:] = goal
        self.data.mocap_pos[self._mocap_id] = pos
        mujoco.mj_kinematics(self.model.ptr, self.data.ptr)

    def hand_to_target(self) -> np.ndarray:
        """target - hand, shape (d,)."""
        return self.target_position() - self.hand_position()

    def hand_jacobian(self) -> np.ndarray:
        """(d, n) d hand / d joint angles, per RADIAN, at the current posture (``mj_jacSite`` of a
        site hand, ``mj_jacBody`` of a body's origin), in the hand space."""
        m, d = self.model.ptr, self.data.ptr
        mujoco.mj_kinematics(m, d)
        mujoco.mj_comPos(m, d)
        jacp = np.zeros((3, m.nv))
        (mujoco.mj_jacSite if self.spec.hand.kind == "site" else mujoco.mj_jacBody)(m, d, jacp, None, self._hand_id)
        return self._jacobian_in_hand_space(jacp[:, self._dofadr])

    def _jacobian_in_hand_space(self, jac: np.ndarray) -> np.ndarray:
        """A world Jacobian (3, n) in the hand space (d, n)."""
        spec = self.spec
        if spec.plane_axes is not None:
            return jac[list(spec.plane_axes)]
        return jac if spec.plane_basis is None else spec.plane_basis @ jac

    def hand_jacobians(self, angles_rad) -> np.ndarray:
        """``hand_jacobian`` at each row of ``angles_rad`` (k, n), the joint angles in radians as
        MuJoCo holds them (``joint_angles``), the other degrees of freedom as they are: (k, d, n),
        in one compiled call (``tasks.batch_kinematics``; the physics is left at the last row)."""
        jac = batch_kinematics.hand_jacobians(self.model.ptr, self.data.ptr, self._qadr, self._dofadr,
                                              self.spec.hand.kind == "site", self._hand_id, angles_rad)
        if self.spec.plane_basis is None:
            return jac[:, list(self.spec.plane_axes)] if self.spec.plane_axes is not None else jac
        return np.array([self._jacobian_in_hand_space(j) for j in jac]).reshape(len(jac), self._dims, -1)

    def joint_ranges_deg(self) -> np.ndarray:
        """(n, 2) joint ranges in degrees, the arm's (``ArmSpec.ranges_deg``)."""
        return np.array(self.spec.ranges_deg)

    def _fast_views(self):
        """Views into MjData for tight loops: (the n joint angles in qpos, the hand in the hand space).

        Writing to / reading from them skips the per-call indexing cost (about 2x faster loops);
        where the joints are not consecutive in qpos, or the hand space is an oblique plane, the
        views index and project on the fly (``tasks.data_views``).
        """
        d = self.data.ptr
        q0, n = int(self._qadr[0]), len(self._qadr)
        qpos = (d.qpos[q0:q0 + n] if np.array_equal(self._qadr, np.arange(q0, q0 + n))
                else IndexedView(d.qpos, self._qadr))
        xyz = self._hand_xyz(d)
        axes = self.spec.plane_axes
        if axes is None:
            hand = xyz if self.spec.plane_basis is None else ProjectedView(xyz, self.spec.plane_basis)
        else:
            hand = xyz[slice(axes[0], axes[1] + 1, axes[1] - axes[0])]
        return qpos, hand

    def step(self, nstep: int = 1) -> None:
        if self.drive is not None and self.drive.tracking and not self.moved_by_task:  # the continuous plant
            with self.check_invalid_state():
                self.effort += self.drive.run(self.model.ptr, self.data.ptr, nstep)
            mujoco.mj_kinematics(self.model.ptr, self.data.ptr)  # the positions of the qpos it ended on
            return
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
        if plant_mode == "continuous":
            self.begin_period(joint_change_deg)
            self.step(self.period_steps)
            return self.period_steps
        if plant_mode != "dynamic":
            raise ValueError(f"plant mode must be one of {PLANT_MODES}, got {plant_mode!r}")
        ranges = self.joint_ranges_deg()
        self.command_posture(np.clip(self.posture() + joint_change_deg, ranges[:, 0], ranges[:, 1]))
        return self._settle()

    def begin_period(self, joint_change_deg) -> None:
        """The continuous plant's command for the next control period: the actuators' reference ramps
        by ``joint_change_deg`` (n,) over its physics steps (``tasks.drive``); ``step`` runs them."""
        if self.drive is None:
            self.check_plant("continuous")  # the refusal, by name
        if self.period_steps is None:
            self.set_control_rate(self.control_rate_hz)
        low, high = self._ranges_rad
        self.drive.track(self.data.ptr, np.radians(joint_change_deg), low, high, self.period_steps, self._timestep)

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
        q = np.radians(np.minimum(np.maximum(np.degrees(qpos[:]) + change_deg, lo), hi))
        qpos[:] = q
        d.qvel[self._dofadr] = 0.0
        if self._servo_ids is not None:
            d.ctrl[self._servo_ids] = q
        mujoco.mj_kinematics(self.model.ptr, d)

    def place_many(self, postures_deg, joint_changes_deg, angles: bool = False):
        """The kinematic step from each of k postures (k, n) by its change (k, n), one after the other;
        returns (postures (k, n), hands (k, d)), with ``angles`` also the joint angles (k, n) in
        radians as MuJoCo holds them. Each row is what ``move(change, 'kinematic')`` gives from that
        posture, to the last bit (the physics is left at the last one), MuJoCo's ``mj_kinematics``
        for all rows in one compiled call (``tasks.batch_kinematics``). For episodes run side by
        side (``tasks.closed_loop``)."""
        d = self.data.ptr
        ranges = self.joint_ranges_deg()
        Q = np.radians(np.minimum(np.maximum(postures_deg + joint_changes_deg, ranges[:, 0]), ranges[:, 1]))
        xyz = batch_kinematics.hand_points(self.model.ptr, d, self._qadr, self.spec.hand.kind == "site",
                                           self._hand_id, Q)
        if self.spec.plane_basis is None:
            hands = self.spec.project(xyz)
        else:  # the projection hand_position makes, point by point
            hands = np.array([self.spec.project(p) for p in xyz]).reshape(len(xyz), self._dims)
        if len(Q):
            d.qvel[self._dofadr] = 0.0
            if self._servo_ids is not None:
                d.ctrl[self._servo_ids] = Q[-1]
        return (np.degrees(Q), hands, Q) if angles else (np.degrees(Q), hands)

    def _settle(self) -> int:
        m, d = self.model.ptr, self.data.ptr
        qadr, dofadr, drive = self._qadr, self._dofadr, self.drive
        tol = np.radians(SETTLE_TOL_DEG)
        max_speed = tol / (SETTLE_CHECK_EVERY * m.opt.timestep)
        steps = stuck = 0
        last_error = np.inf
        while steps < MAX_SETTLE_STEPS:
            n = min(SETTLE_CHECK_EVERY, MAX_SETTLE_STEPS - steps)
            if drive.every_step:
                for _ in range(n):
                    mujoco.mj_step1(m, d)
                    drive.apply(m, d)
                    mujoco.mj_step2(m, d)
            else:
                mujoco.mj_step(m, d, n)
            steps += n
            error = np.max(np.abs(d.qpos[qadr] - drive.reference))
            if np.max(np.abs(d.qvel[dofadr])) >= max_speed:
                stuck, last_error = 0, error
                continue
            if error < tol:
                break
            # slow, short of the command: blocked (a contact, a limit) once it no longer closes in
            stuck = stuck + 1 if last_error - error < STALL_PROGRESS * tol else 0
            last_error = error
            if stuck >= STALL_CHECKS:
                break
        mujoco.mj_forward(m, d)  # site positions for the qpos mj_step ended on
        return steps


def load_physics(arm=paper_arm.MODEL_PATH) -> ArmPhysics:
    """The physics of an arm: an ``ArmSpec`` (the file with the user's choices), or an MJCF path
    (its defaults). A missing file -> FileNotFoundError; one whose arm cannot be read -> ArmFileError."""
    if not isinstance(arm, ArmSpec):
        path = Path(arm)
        if not path.is_file():
            raise FileNotFoundError(f"arm model not found: {path}")
        arm = ArmSpec.from_mjcf(path)  # every problem named, with the file
    return ArmPhysics.of_arm(load_arm(arm))


def arm_spec(arm: "ArmLike" = None) -> ArmSpec:
    """The ``ArmSpec`` an ``arm`` argument names: an ``ArmSpec`` or an ``ArmPhysics``'s own; an MJCF
    path, or None for the paper's arm, that file's defaults (read once per file, cached)."""
    if isinstance(arm, ArmSpec):
        return arm
    if isinstance(arm, ArmPhysics):
        return arm.spec
    if arm is not None and not isinstance(arm, (str, os.PathLike)):
        raise TypeError(f"arm must be None (the paper's arm), an MJCF path, an ArmSpec or an ArmPhysics, got "
                        f"{type(arm).__name__}")
    path = Path(paper_arm.MODEL_PATH if arm is None else arm)
    if not path.is_file():
        raise FileNotFoundError(f"arm model not found: {path}")
    return _default_spec(str(path.resolve()))


@functools.lru_cache(maxsize=16)
def _default_spec(resolved: str) -> ArmSpec:
    return ArmSpec.from_mjcf(resolved)


class _ByArm:
    """A small cache keyed by an arm (``ArmSpec.key``): the last ``size`` arms' values."""

    def __init__(self, make, size: int = 8):
        self.make, self.size, self.items = make, size, {}

    def __call__(self, spec: ArmSpec):
        key = spec.key
        if key not in self.items:
            if len(self.items) >= self.size:
                self.items.pop(next(iter(self.items)))
            self.items[key] = self.make(spec)
        return self.items[key]


_UTILITY = _ByArm(load_physics)


def utility_physics(arm: "ArmLike" = None) -> ArmPhysics:
    """A private physics of an arm (``arm_spec``; default the paper's), one per arm, cached: for
    batch computations (hand positions, training samples) that must not disturb a caller's state."""
    return _UTILITY(arm_spec(arm))


_KINEMATICS = _ByArm(lambda spec: TrueKinematics(_UTILITY(spec)))


def true_kinematics(arm: "ArmLike" = None) -> "TrueKinematics":
    """The true kinematics of an arm (``arm_spec``; default the paper's) on its private physics
    (``utility_physics``), one per arm, cached (a planner keeps its graph of them)."""
    return _KINEMATICS(arm_spec(arm))


def control_ranges(physics: ArmPhysics) -> np.ndarray:
    """The joint ranges (n, 2), degrees, that the controllers and the forward model use: the paper's
    constants ``paper_arm.JOINT_RANGES_DEG`` for its arm (SPEC's numbers exactly; the model's own come back
    from radians a few ulps off), the model's own for any other arm."""
    return paper_arm.JOINT_RANGES_DEG if paper_arm.is_paper_arm(physics.spec) else physics.joint_ranges_deg()


#: What an ``arm`` argument may be: None (the paper's arm), an MJCF path (its defaults), an
#: ``ArmSpec`` (a file with the user's choices) or a loaded ArmPhysics.
ArmLike = Union[str, os.PathLike, ArmSpec, "ArmPhysics", None]
#: Joints named by name or index (e.g. ``locked_joints``).
JointRefs = Sequence[Union[int, str]]


def arm_physics(arm: ArmLike = None) -> ArmPhysics:
    """The physics an ``arm`` argument names: an ``ArmPhysics`` as it is; otherwise the arm's cached
    private physics (``utility_physics``)."""
    if isinstance(arm, ArmPhysics):
        return arm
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
    d.qpos[:] = saved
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
