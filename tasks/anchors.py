"""A second ceiling beside ``oracle``: differential inverse kinematics by mink (Zakka's MuJoCo IK).

``oracle`` is the project's own damped pseudo-inverse on MuJoCo's true Jacobian; ``MinkInverse``
asks an independent, widely used IK library the same question, so a result of the closed loop can be
read against two anchors that do not share code. Each call solves one step of mink's quadratic
program at the current posture:

    min over dq   |J dq - e|^2 + c^2 |dq - (q_mid - q)|^2 + damping |dq|^2    subject to  the joint limits

with a position-only ``FrameTask`` on the arm's hand point (its site or body; orientation cost 0; the target keeps the
hand's current orientation, so the task error is the position error alone), a small ``PostureTask``
toward the middle of the joint ranges (cost c), mink's ``ConfigurationLimit`` (a step may go at most
``limit_gain`` of the way to a limit) and the QP solver ``daqp``. The result, in degrees, is rescaled to ``step_deg``
as every controller's command is
(``control.inverse.Controller``), so mink chooses the direction and the loop the step length.

The controller keeps its own MjModel, MjData and mink ``Configuration`` (built from the arm's MJCF
file, any arm of the convention of ``tasks.arm_spec``) and ignores the Jacobians it is handed: it is
called like every controller, ``(jacobians, numerosity, fitness, posture_deg, hand, goal)``, and
runs in either engine of the closed loop (``commands``: one QP per episode, side by side)::

    run_episode(reaching.environment(t, physics=physics), TrueFeed(physics), MinkInverse(physics))
"""
from __future__ import annotations

import math

import mink
import mujoco
import numpy as np
import qpsolvers

from control.inverse import Controller
from tasks import paper_arm
from tasks.physics import ArmPhysics
from tasks.postures import finite_vector, measured_postures

__all__ = ["MinkInverse"]
#: The paper's arm's damping: the oracle's, 0.01 hand units per radian, squared (mink's ``damping``
#: is added to J^T J, the oracle's squared one to J J^T).
_PAPER_DAMPING = 1e-4


class MinkInverse(Controller):
    """mink's differential IK step toward the goal, rescaled to ``step_deg`` (module docstring).

    Parameters, and why. Measured on the paper's arm (the 78 tests at test borders 0.3 and 0.1:
    reached, path efficiency, mean steps of the reached tests) and on the 3-D arms (100 random start
    postures and goals over the full ranges, seed 0, 300 steps: the share brought within 0.01 m);
    the oracle there: 78, 0.9999, 40.6 / 70, 0.9971; arm_7dof 0.97, arm_4dof 0.60. With the
    defaults: 78, 0.9999, 42.2 / 71, 0.9997, 85.5; arm_7dof 0.96, arm_4dof 0.60.

    - ``lookahead`` (hand units; default: the farthest one step of ``step_deg`` can move the hand,
      ``radians(step_deg) * reach``, 0.113 on the paper's arm, 0.021 m on ``arm_4dof``): the task's
      target is the goal, but at most this far from the hand along the line to it, so the QP's
      linearisation holds over its step. The goal itself as the target (``lookahead=inf``) curves
      the path where the full Gauss-Newton step runs into a joint limit (path efficiency 0.989
      instead of 0.9997 at border 0.1);
    - ``damping`` (mink's Levenberg-Marquardt term, added to J^T J; default the oracle's 0.01
      squared on the paper's arm, scaled by (reach / 3.6)^2 on other arms, so it bends the step as
      much on an arm in metres): 1e-3 gave the same counts and efficiencies;
    - ``posture_cost`` = 0.01, ``posture_gain`` = 0.1: a mink ``PostureTask`` toward the middle of the
      joint ranges, of cost ``posture_cost * reach`` per radian (so it weighs as much against the
      hand task, whose target is ``lookahead`` away, on an arm of any size), asking each step for
      ``posture_gain`` of the way there. It keeps redundant arms off their limits, as the oracle's
      null-space term does: without it arm_7dof 0.90, arm_4dof 0.59. Along the joint changes that do
      not move the hand nothing opposes it, so the gain decides how much of each 1.8 degrees goes
      there: gain 1 reached as much (0.97, 0.62) but took 48.2 steps at border 0.3, 0.03 lost on
      arm_7dof (0.95); cost 0.05 lost tests at border 0.1 (67);
    - ``min_progress`` = 0.01: where the QP's step would move the hand less than this fraction of
      the way it was asked (first order, through MuJoCo's Jacobian), the command is zeros (no usable
      direction: the task's 'stalled'). That is a local minimum of the distance within the joint
      limits (at border 0.1: shoulder and elbow at their limits, the goal 3 units away); without
      the rule the 1.8-degree steps hop across the minimum until the step budget is spent (7
      timeouts of 1000 steps instead of 7 stalls at border 0.1);
    - ``limit_gain`` = 0.95: mink's default for ``ConfigurationLimit``;
    - ``dt`` = 1: one QP step is one control step (mink returns dq / dt; we take dq). It matters only
      with a velocity limit, and none is used: a per-joint limit of 1.8 degrees per step clipped the
      direction to the corners of its box (path efficiency 0.905 at border 0.3, measured before the
      posture task was added);
    - ``solver`` 'daqp': a dual active-set solver for small dense QPs, the one ``qpsolvers[daqp]``
      brings (the only one installed here; any name in ``qpsolvers.available_solvers`` works).
    """

    def __init__(self, physics: ArmPhysics, step_deg: float = 1.8, norm: str = "l2", *,
                 lookahead: float | None = None, damping: float | None = None, posture_cost: float = 0.01,
                 posture_gain: float = 0.1, min_progress: float = 0.01, limit_gain: float = 0.95, dt: float = 1.0,
                 solver: str = "daqp", approach: float | None = None):
        super().__init__(step_deg, norm, approach=approach)
        if not isinstance(physics, ArmPhysics):
            raise TypeError(f"MinkInverse builds on an ArmPhysics (its MuJoCo model), got {type(physics).__name__}")
        self.spec = physics.spec
        scale = self.spec.reach / paper_arm.REACH
        lookahead = math.radians(self.step_deg) * self.spec.reach if lookahead is None else lookahead
        damping = _PAPER_DAMPING * scale * scale if damping is None else damping
        self.lookahead = _number("lookahead", lookahead, positive=True, finite=False)
        self.damping = _number("damping", damping)
        self.posture_cost = _number("posture_cost", posture_cost)
        self.posture_gain = _number("posture_gain", posture_gain, at_most=1.0)
        self.min_progress = _number("min_progress", min_progress)
        self.limit_gain = _number("limit_gain", limit_gain, positive=True, at_most=1.0)
        self.dt = _number("dt", dt, positive=True)
        if solver not in qpsolvers.available_solvers:
            raise ValueError(f"QP solver {solver!r} is not installed; installed: "
                             f"{', '.join(qpsolvers.available_solvers) or 'none'}")
        self.solver = solver
        self._beyond = 1.0
        self.model = physics.model.ptr  # read only; the IK has its own MjData
        self.configuration = mink.Configuration(self.model)
        self.data = self.configuration.data
        self._qadr, self._dofadr = physics._qadr.copy(), physics._dofadr.copy()  # the arm's joints
        hand = self.spec.hand
        self._site = hand.kind == "site"
        self._hand_id = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_SITE if self._site else
                                          mujoco.mjtObj.mjOBJ_BODY, hand.name)
        self._dims = self.spec.hand_dims
        self._jacp = np.zeros((3, self.model.nv))
        self.hand_task = mink.FrameTask(hand.name, hand.kind, position_cost=1.0, orientation_cost=0.0)
        self.limits = [mink.ConfigurationLimit(self.model, gain=self.limit_gain)]
        self.tasks = [self.hand_task]
        if self.posture_cost > 0:
            centre = self.data.qpos.copy()
            joints = physics._joint_ids
            middle = self.model.jnt_range[joints].mean(axis=1)
            centre[self._qadr] = np.where(self.model.jnt_limited[joints], middle, 0.0)  # unlimited: 0
            posture_task = mink.PostureTask(self.model, cost=self.posture_cost * self.spec.reach,
                                            gain=self.posture_gain)
            posture_task.set_target(centre)
            self.tasks.append(posture_task)
        #: what the last call found: the QP's predicted fraction of the asked hand change (nan before)
        self.last_progress = math.nan

    @property
    def batched(self) -> bool:
        """True: ``commands`` steps episodes side by side, one QP each (``Controller.commands_each``,
        as one episode's call solves it)."""
        return True

    def commands(self, jacobians, numerosity, fitness, offsets, postures_deg, hands, goals, episodes=None):
        """One step of episodes side by side (``Controller.commands``; the Jacobians are not used)."""
        return self.commands_each(jacobians, numerosity, fitness, offsets, postures_deg, hands, goals, episodes)

    def _world(self, change: np.ndarray) -> np.ndarray:
        return _lifted(self.spec, change)

    def _posture(self, posture_deg) -> np.ndarray:
        ranges = self.spec.ranges_deg  # a simulated plant may stand a hair beyond a limit
        return measured_postures(finite_vector(posture_deg, len(ranges), "posture_deg"), ranges, self.spec.joint_names)

    def raw_command(self, jacobians, numerosity, fitness, posture_deg, hand, goal):
        """mink's joint change in degrees toward ``goal`` from ``posture_deg`` (before rescaling), or
        zeros where it would not move the hand toward the goal; ``jacobians``, ``numerosity`` and
        ``fitness`` are not used (may be None). ``hand`` and ``goal``: (d,) in the arm's hand space."""
        posture = self._posture(posture_deg)
        want = self._world(finite_vector(goal, self._dims, "goal") - finite_vector(hand, self._dims, "hand"))
        distance = float(np.linalg.norm(want))
        n = len(posture)
        self._beyond = 1.0  # how much farther the goal is than the target the QP was given
        if distance == 0.0:
            self.last_progress = math.nan
            return np.zeros(n)
        if distance > self.lookahead:
            want *= self.lookahead / distance
            self._beyond = distance / self.lookahead
        q = self.data.qpos.copy()
        q[self._qadr] = np.radians(posture)
        self.configuration.update(q)
        here = self.configuration.get_transform_frame_to_world(self.spec.hand.name, self.spec.hand.kind)
        xyz = self.data.site_xpos[self._hand_id] if self._site else self.data.xpos[self._hand_id]
        self.hand_task.set_target(mink.SE3.from_rotation_and_translation(here.rotation(), xyz + want))
        velocity = mink.solve_ik(self.configuration, self.tasks, self.dt, self.solver, damping=self.damping,
                                 limits=self.limits)
        dq = velocity[self._dofadr] * self.dt
        (mujoco.mj_jacSite if self._site else mujoco.mj_jacBody)(self.model, self.data, self._jacp, None,
                                                                  self._hand_id)
        self.last_progress = float(want @ (self._jacp[:, self._dofadr] @ dq)) / float(want @ want)
        if not self.last_progress >= self.min_progress:
            return np.zeros(n)
        return np.degrees(dq)


    def _scaled(self, u):
        """With ``approach``, the step toward a target ``lookahead`` away stands for the whole way to the
        goal scaled down (to first order), so the arm slows only where the goal itself is near."""
        if self.approach is None or self._beyond == 1.0:
            return super()._scaled(u)
        return super()._scaled(u * self._beyond)


def _lifted(spec, change: np.ndarray) -> np.ndarray:
    """A change in the hand space (d,) as a world vector (3,): in a planar arm's plane."""
    if spec.plane_axes is not None:
        out = np.zeros(3)
        out[list(spec.plane_axes)] = change
        return out
    return change if spec.plane_basis is None else spec.plane_basis.T @ change


def _number(name: str, value, positive: bool = False, at_most: float = math.inf, finite: bool = True) -> float:
    """``value`` as a float, or ValueError: not a number, NaN, negative (zero too if ``positive``),
    above ``at_most``, or infinite (unless not ``finite``)."""
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a number, got {value!r}") from None
    low_ok = x > 0 if positive else x >= 0
    if finite and math.isinf(x):
        raise ValueError(f"{name} must be finite, got {value!r}")
    if not (low_ok and x <= at_most):
        bounds = f"{'(0' if positive else '[0'}, {at_most:g}]" if at_most < math.inf else (
            "positive" if positive else "non-negative")
        raise ValueError(f"{name} must be {'in ' + bounds if at_most < math.inf else 'a ' + bounds + ' number'}, "
                         f"got {value!r}")
    return x
