"""How an arm's own actuators realise a wanted posture in the simulated plant (the one home for it,
used by every plant mode that simulates: ``tasks.physics.ArmPhysics``).

Two ways to be driven: ``hold`` a posture (the dynamic plant: the arm settles there), or ``track``
a ramp of references over one control period (the continuous plant: the controller's joint change
per period is a joint-velocity command, the reference moving from where it was by that change, at
that speed, physics step by physics step, ``advance``). The ramp's reference integrates the
commands (so a lagging arm catches up) but never leads the measured posture by more than
``MAX_LEAD_DEG`` per joint (anti-windup: an arm blocked by a contact, or by motors too weak to
follow, does not wind up a reference far ahead of it).

- **Position servos** (the file's ``position`` actuators: the shipped arms): the wanted posture is
  their set point, as the file made them; MuJoCo's servo law does the rest.
- **Motors** (torque actuators, as most arms of RL suites have: dm_control's reacher and
  manipulator, Gymnasium's): a PD law with gravity compensation drives them, each physics step,
  ``tau = M_jj w^2 (q_ref - q) - (2 w M_jj - b_j) qdot + qfrc_bias`` per arm joint: ``M_jj`` the
  joint's own diagonal of MuJoCo's joint-space inertia at the current posture (so the gains follow
  the arm's mass wherever it is), ``w`` the loop's natural frequency, ``b_j`` the file's own damping
  of the joint, counted in so that the loop with it is critically damped (a joint damped more
  heavily than that gets a faster ``w``, ``b_j / (2 M_jj)``), ``qfrc_bias`` MuJoCo's bias forces
  (gravity and Coriolis: what a real arm's controller compensates; less the gravity the file
  compensates itself, ``gravcomp``), the command
  ``tau / (gear * gain)`` clipped to the motor's own control range, so the arm is driven as its
  authors built it: no stronger than its motors.

Why motors keep their file's motors rather than get servos added: the motors, their gear and their
limits are the arm as its authors wrote it; a servo added at load time would be another arm. ``w``
is ``min(2 pi 4 Hz, 0.25 / timestep)``: slow enough for the file's time step to integrate it stably
(dm_control's reacher steps 20 ms, so 12.5 rad/s there), fast enough to settle a 1.8-degree step
within a second.

An arm joint without an actuator, or with one of neither kind, cannot be driven: ``drive_class``
refuses it by name, before any work (the kinematic plant needs no actuator).
"""
from __future__ import annotations

import math

import mujoco
import numpy as np

__all__ = ["Drive", "ServoDrive", "MotorDrive", "DriveError", "NATURAL_HZ", "MAX_LEAD_DEG", "drive_class"]

#: The motors' PD loop's natural frequency (Hz) where the time step allows it.
NATURAL_HZ = 4.0
#: The continuous plant's reference leads the measured posture by at most this much per joint (degrees).
MAX_LEAD_DEG = 5.0


class DriveError(ValueError):
    """The arm's actuators cannot drive it in a simulated plant mode (the message names the joints)."""


class Drive:
    """The arm's actuators, driven toward a reference posture (radians, one per arm joint)."""

    #: whether ``apply`` must run before every physics step (the motors' law) or never (servos)
    every_step = False
    #: whether ``run`` counts the effort (the motors' torques; a servo's force is not the controller's)
    counts_effort = False

    def __init__(self, actuator_ids: np.ndarray, qadr: np.ndarray, dofadr: np.ndarray):
        self.ids, self.qadr, self.dofadr = actuator_ids, qadr, dofadr
        self.reference = np.zeros(len(actuator_ids))
        #: the reference's speed (rad/s): 0 holding a posture, the ramp's while tracking one
        self.velocity = np.zeros(len(actuator_ids))
        self.tracking = False
        self._lead = math.radians(MAX_LEAD_DEG)
        self._fractions = {}
        # the arm's actuators as a slice of MjData.ctrl where they are consecutive (faster to write)
        i0 = int(actuator_ids[0]) if len(actuator_ids) else 0
        consecutive = np.array_equal(actuator_ids, np.arange(i0, i0 + len(actuator_ids)))
        self._slots = slice(i0, i0 + len(actuator_ids)) if consecutive else actuator_ids

    @staticmethod
    def of(model: mujoco.MjModel, spec, qadr: np.ndarray, dofadr: np.ndarray) -> "Drive":
        """The drive of an arm (its ``ArmSpec``'s actuators, ``drive_class``)."""
        cls = drive_class(spec)
        ids = np.array([a[2] for a in spec.actuators])  # by index: RL suites' actuators often have no name
        joints = [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, n) for n in spec.joint_names]
        if np.any(model.actuator_trnid[ids, 0] != joints):  # the loaded model's actuators are the file's
            raise DriveError(f"{spec.path.name}: the loaded model's actuators {ids.tolist()} do not drive the arm's "
                             f"joints {list(spec.joint_names)}")
        return cls(model, ids, qadr, dofadr) if cls is MotorDrive else cls(ids, qadr, dofadr, model)

    def hold(self, data, q_rad: np.ndarray) -> None:
        """The posture the arm is to reach (and hold), radians."""
        self.reference[:] = q_rad
        self.velocity[:] = 0.0
        self.tracking = False

    def track(self, data, change_rad: np.ndarray, low: np.ndarray, high: np.ndarray, steps: int,
              timestep: float) -> None:
        """A ramp for the next ``steps`` physics steps: the reference moves by ``change_rad`` from
        where it is, kept within [``low``, ``high``] (the joint ranges, radians) and within
        ``MAX_LEAD_DEG`` of the measured posture at the end (module docstring); ``run`` walks it."""
        q = data.qpos[self.qadr]
        end = self.reference + change_rad  # (np.clip written out: a third of the time, the same values)
        np.minimum(np.maximum(end, q - self._lead, out=end), q + self._lead, out=end)
        np.minimum(np.maximum(end, low, out=end), high, out=end)
        delta = end - self.reference
        fractions = self._fractions.get(steps)
        if fractions is None:
            fractions = self._fractions[steps] = (np.arange(1, steps + 1) / steps)[:, None]
        #: the reference at the end of each physics step of the period, (steps, n)
        self._ramp = self.reference + delta * fractions
        self._k = 0
        np.divide(delta, steps * timestep, out=self.velocity)
        self.tracking = True

    def run(self, model, data, steps: int) -> float:
        """``steps`` physics steps along the ramp (``track``; past its end the reference stays there,
        at rest), the actuators commanded before each; returns the effort spent: the integral of the
        squared actuator forces over the time."""
        m, d = model, data
        effort = 0.0
        dt = float(m.opt.timestep)
        forces = d.actuator_force
        ids = self._slots
        for _ in range(steps):
            mujoco.mj_step1(m, d)
            self._next_reference()
            self.apply(m, d)
            mujoco.mj_step2(m, d)
            f = forces[ids]
            effort += float(f @ f) * dt
        return effort

    def _next_reference(self) -> None:
        if self._k < len(self._ramp):
            self.reference[:] = self._ramp[self._k]
            self._k += 1
        else:
            self.velocity[:] = 0.0

    def bandwidth(self, model, data) -> float:
        """The slowest arm joint's natural frequency under this drive (rad/s), at the posture of
        ``data`` (its joint-space inertia computed): how fast an outer loop may ask it to move."""
        raise NotImplementedError

    def apply(self, model, data) -> None:
        """The actuators' commands for the current state (after ``mj_step1``)."""

    def rest(self, data) -> None:
        """The commands of an arm put at rest at its reference (a reset)."""


def drive_class(spec) -> type:
    """How the simulated plant drives an arm (its ``ArmSpec``): ``ServoDrive`` where every arm joint
    has a position servo, ``MotorDrive`` where every one has a motor; DriveError naming the joints
    otherwise."""
    kinds = [a[0] if a else None for a in spec.actuators]
    if kinds and all(k == "position" for k in kinds):
        return ServoDrive
    if kinds and all(k == "motor" for k in kinds):
        return MotorDrive
    bad = [f"{n} ({a[0]} actuator {a[1]!r})" if a else f"{n} (none)"
           for n, a in zip(spec.joint_names, spec.actuators) if not a or a[0] not in ("position", "motor")]
    mixed = "" if bad else " (a mix of position servos and motors)"
    raise DriveError(f"{spec.path.name}: the simulated plant drives an arm through its own position servos or "
                     f"motors, one kind on every arm joint{mixed}; "
                     + (f"these joints have neither: {', '.join(bad)}" if bad else "give one kind")
                     + " (the kinematic plant needs no actuator)")


class ServoDrive(Drive):
    """The file's position servos: the reference is their set point. Tracking a ramp, the set point
    leads the reference by ``(kv + b) / kp`` times the ramp's speed (``kp``, ``kv`` the servo's gains,
    ``b`` the joint's damping in the file): the servo's force ``kp (ctrl - q) - kv qdot`` less the
    joint's ``b qdot`` is then ``kp (r - q) + (kv + b) (v - qdot)``, a PD law with the speed fed
    forward, so the arm follows the ramp without the lag ``(kv + b) v / kp`` a plain set point leaves."""

    def __init__(self, actuator_ids, qadr, dofadr, model=None):
        super().__init__(actuator_ids, qadr, dofadr)
        kp = model.actuator_gainprm[actuator_ids, 0] if model is not None else np.ones(len(actuator_ids))
        kv = -model.actuator_biasprm[actuator_ids, 2] if model is not None else np.zeros(len(actuator_ids))
        if model is not None:
            kv = kv + model.dof_damping[dofadr]
        self._lead_s = np.where(kp > 0, kv / np.where(kp > 0, kp, 1.0), 0.0)

    def hold(self, data, q_rad):
        super().hold(data, q_rad)
        data.ctrl[self.ids] = q_rad

    def apply(self, model, data):
        data.ctrl[self.ids] = self.reference + self._lead_s * self.velocity

    def bandwidth(self, model, data):
        inertia = data.M[model.M_rowadr[self.dofadr] + model.M_rownnz[self.dofadr] - 1]
        return float(np.min(np.sqrt(model.actuator_gainprm[self.ids, 0] / inertia)))

    def run(self, model, data, steps):
        """``Drive.run`` for servos: their set points do not depend on the state, so the period's are
        computed at once and each physics step is one ``mj_step`` (a third of the cost). No effort
        is counted (0.0): a servo's force is its own business, a motor's torque the controller's."""
        n = min(steps, len(self._ramp) - self._k)
        setpoints = self._ramp[self._k:self._k + n] + self._lead_s * self.velocity
        m, d, ctrl, slots = model, data, data.ctrl, self._slots
        for k in range(n):
            ctrl[slots] = setpoints[k]
            mujoco.mj_step(m, d)
        self._k += n
        if n:
            self.reference[:] = self._ramp[self._k - 1]
        if n < steps:  # past the ramp's end: at rest on its last reference
            self.velocity[:] = 0.0
            self.apply(m, d)
            mujoco.mj_step(m, d, steps - n)
        return 0.0

    def rest(self, data):
        data.ctrl[self.ids] = self.reference


class MotorDrive(Drive):
    """The file's motors through the PD law with gravity compensation (module docstring)."""

    every_step = True
    counts_effort = True

    def __init__(self, model, actuator_ids, qadr, dofadr):
        super().__init__(actuator_ids, qadr, dofadr)
        self.w = min(2.0 * math.pi * NATURAL_HZ, 0.25 / float(model.opt.timestep))
        self.gain = model.actuator_gear[actuator_ids, 0] * model.actuator_gainprm[actuator_ids, 0]
        if np.any(self.gain == 0):
            raise DriveError("a motor with zero gear or gain cannot drive its joint")
        limited = model.actuator_ctrllimited[actuator_ids].astype(bool)
        self.low = np.where(limited, model.actuator_ctrlrange[actuator_ids, 0], -np.inf)
        self.high = np.where(limited, model.actuator_ctrlrange[actuator_ids, 1], np.inf)
        # where each arm dof's diagonal entry of the joint-space inertia sits in MjData.M (CSR rows:
        # a row's last entry is its diagonal)
        self._diagonal = model.M_rowadr[dofadr] + model.M_rownnz[dofadr] - 1
        self._damping = model.dof_damping[dofadr].copy()
        self._w_max = 0.25 / float(model.opt.timestep)

    def apply(self, model, data):
        inertia = data.M[self._diagonal]
        # a joint the file damps heavily: the loop's frequency raised so that its damping with the
        # file's is critical, the file's damping counted in (never above what the time step integrates)
        w = np.minimum(np.maximum(self.w, self._damping / (2.0 * inertia)), self._w_max)
        q, v = data.qpos[self.qadr], data.qvel[self.dofadr]
        tau = (inertia * w * w * (self.reference - q) - np.maximum(2.0 * w * inertia - self._damping, 0.0) * v
               + data.qfrc_bias[self.dofadr] - data.qfrc_gravcomp[self.dofadr])
        if self.tracking:  # the ramp's speed fed forward: the loop tracks it with no lag in steady state
            tau = tau + 2.0 * w * inertia * self.velocity
        data.ctrl[self.ids] = np.clip(tau / self.gain, self.low, self.high)

    def rest(self, data):
        data.ctrl[self.ids] = 0.0

    def bandwidth(self, model, data):
        return float(self.w)
