"""Reaching with an arm as a dm_control task (SPEC section 3), for any arm of the testbed's
convention (``arm``: None for the paper's planar arm, an MJCF path, or an ``ArmPhysics``).

- The tests: ``tasks.reach_tests`` (``ReachTest``, each arm's ``suite_tests``, ``load_tests``,
  ``random_tests``, ``success_radius``: 0.05 for the paper's arm, scaled by reach for others),
  re-exported here as the suite's domains do.
- ``ReachTask``: a ``dm_control.suite.base.Task`` in the style of the suite's ``reacher.py``, and the
  one definition of an episode (the batched engine of ``tasks.closed_loop`` implements exactly this,
  tested): the start posture and the goal of a test; the action, a joint change in degrees, each
  joint clipped to +-``MAX_ACTION_DEG``; a control step as ``ArmPhysics.move`` means it in the plant
  mode ('kinematic' or 'dynamic'); reward 1 within the success radius (0.05) of the goal; and the
  outcomes (``OUTCOMES``, decided by ``decide_outcomes`` after every step):

  - ``'reached'``: the hand came within the success radius of the goal (discount 0);
  - ``'stalled'``: the action was all zeros (the controller found no usable direction; no step is
    taken), or the arm did not move for ``STALL_STEPS`` steps in a row (pushing against a joint
    limit: a deterministic loop would repeat the same step for ever; three steps so that the
    zero-joint method's turns get their chance) (discount 0);
  - ``'timeout'``: ``max_steps`` steps were spent (discount 1: the episode was cut, not ended);
  - ``'unreachable'``: with ``locked_joints`` (joints the task never moves: their action entries are
    set to 0), the goal is out of reach of the joints left free (decided at the start, from the
    arm's own kinematics, ``locked_unreachable``; no step is taken) (discount 0);
  - ``'no_model'``: the agent had no model for the current posture (an empty population); the agent
    reports it (``tasks.closed_loop``), the task never decides it.

  The task keeps the episode's trajectory (``postures``, ``hands``) for the records.
- ``SUITE`` / ``load``: a tagged registry, so ``load('reach', test=..., plant_mode='kinematic')`` gives
  a ``control.Environment`` that runs in any dm_env loop.

Choice where the paper is silent: the step budget (1000 steps; with 1.8 degree steps even the longest
straight joint-space path between two postures takes under 200).
"""

from __future__ import annotations

import collections
import math
import os

import numpy as np
from dm_control.rl import control
from dm_control.suite import base
from dm_control.utils import containers, rewards
from dm_env import specs
from numpy.typing import ArrayLike

from tasks import arm as arm_model, reachability
from tasks.arm_spec import ArmSpec
from tasks.reach_tests import (DEFAULT_TEST_BORDER, SUCCESS_RADIUS, SUITE_SEED, SUITE_SIZE, ReachTest,
                               check_test, closest_distances, load_tests, random_tests, save_tests,
                               success_radius, success_radius_or_default, suite_file, suite_tests, level_tests,
                               write_suite)

__all__ = [
    "SUCCESS_RADIUS",
    "MAX_ACTION_DEG",
    "DEFAULT_MAX_STEPS",
    "DEFAULT_TEST_BORDER",
    "STALL_STEPS",
    "OUTCOMES",
    "PLANT_MODES",
    "success_radius",
    "success_radius_or_default",
    "hand_distances",
    "locked_joint_indices",
    "locked_unreachable",
    "check_test",
    "decide_outcomes",
    "ReachTest",
    "suite_tests",
    "level_tests",
    "load_tests",
    "save_tests",
    "random_tests",
    "suite_file",
    "write_suite",
    "closest_distances",
    "SUITE_SEED",
    "SUITE_SIZE",
    "SHIPPED_ARMS",
    "ReachTask",
    "SUITE",
    "reach",
    "load",
]

#: Largest joint change per step and joint, degrees: the paper's total step is 1.8 degrees.
MAX_ACTION_DEG = 1.8
DEFAULT_MAX_STEPS = 1000
#: The arm has not moved for this many steps in a row: 'stalled'.
STALL_STEPS = 3
#: Joint change (degrees) below which a step counts as no movement.
STILL_DEG = 1e-9
OUTCOMES = ("reached", "timeout", "stalled", "no_model", "unreachable")
PLANT_MODES = arm_model.PLANT_MODES


# --------------------------------------------------------------------------------------------------
# the rules of an episode, on arrays (one row per episode), for the task and the batched engine


def hand_distances(hands: np.ndarray, goals: np.ndarray) -> np.ndarray:
    """|hand - goal| per row of (n, d) arrays, written out so that every engine gets the same bits."""
    d = hands - goals
    s = d[:, 0] * d[:, 0] + d[:, 1] * d[:, 1]
    for c in range(2, d.shape[1]):
        s = s + d[:, c] * d[:, c]
    return np.sqrt(s)


def locked_joint_indices(locked: arm_model.JointRefs, spec: ArmSpec) -> tuple[int, ...]:
    """Joint names or indices -> sorted indices of the arm's joints; ValueError naming an unknown
    joint, a duplicate, or a lock of every joint."""
    out = []
    for j in locked or ():
        if isinstance(j, (int, np.integer)) and not isinstance(j, bool):
            if not 0 <= j < spec.n_joints:
                raise ValueError(f"locked joint index {j} is out of range: {spec.describe()}")
            idx = int(j)
        elif isinstance(j, str) and j in spec.joint_names:
            idx = spec.joint_names.index(j)
        else:
            raise ValueError(f"cannot lock joint {j!r}: not a joint of {spec.describe()}")
        if idx in out:
            raise ValueError(f"joint {spec.joint_names[idx]!r} is locked twice")
        out.append(idx)
    if len(out) >= spec.n_joints:
        raise ValueError(f"cannot lock every joint of {spec.describe()}")
    return tuple(sorted(out))


def locked_unreachable(physics: arm_model.ArmPhysics, start: ArrayLike, goal: ArrayLike, locked: tuple[int, ...], radius: float) -> bool:
    """Whether ``goal`` is out of reach (by more than ``radius``) of an arm whose ``locked`` joints stay
    at their ``start`` angles: ``reachability.closest_posture`` with those ranges collapsed."""
    if not locked:
        return False
    ranges = physics.joint_ranges_deg().copy()
    ranges[list(locked)] = np.asarray(start, dtype=float)[list(locked), None]
    _, dist = reachability.closest_posture(goal, physics, ranges)
    return dist > radius


def decide_outcomes(distance: ArrayLike, still: ArrayLike, steps: ArrayLike, success_radius: float, max_steps: int) -> np.ndarray:
    """The outcome of each episode after a step (or at the start), '' while it runs: 'reached' within
    the radius, else 'stalled' after ``STALL_STEPS`` still steps, else 'timeout' once ``max_steps``
    steps are spent. ``distance``, ``still`` (steps in a row without movement) and ``steps``: (n,)."""
    distance, still, steps = np.asarray(distance), np.asarray(still), np.asarray(steps)
    return np.where(distance <= success_radius, "reached",
                    np.where(still >= STALL_STEPS, "stalled",
                             np.where(steps >= max_steps, "timeout", ""))).astype(object)


# --------------------------------------------------------------------------------------------------
# the dm_control task


class ReachTask(base.Task):
    """Move the hand from the test's start posture to within ``success_radius`` of its goal (see the
    module docstring for the rules). After an episode: ``outcome``, ``steps``, ``postures`` and
    ``hands`` (the trajectory, row 0 the start), ``min_distance``.
    """

    def __init__(self, test: ReachTest, plant_mode: str = "kinematic", max_steps: int = DEFAULT_MAX_STEPS,
                 success_radius: float | None = None, max_action_deg: float = MAX_ACTION_DEG,
                 locked_joints=(), random=None):
        if plant_mode not in PLANT_MODES:
            raise ValueError(f"plant_mode must be one of {PLANT_MODES}, got {plant_mode!r}")
        if not isinstance(test, ReachTest):
            raise TypeError(f"test must be a ReachTest, got {type(test).__name__}")
        max_steps = int(max_steps)
        if max_steps < 0:
            raise ValueError(f"max_steps must be >= 0, got {max_steps}")
        if success_radius is not None and not (math.isfinite(success_radius) and success_radius >= 0):
            raise ValueError(f"success_radius must be a non-negative number, got {success_radius!r}")
        self.test = test
        self.plant_mode = plant_mode
        self.max_steps = max_steps
        #: None until the first episode: then the arm's default (``success_radius(arm)``)
        self.success_radius = None if success_radius is None else float(success_radius)
        self.max_action_deg = float(max_action_deg)
        self.locked_joints = tuple(locked_joints or ())  # names or indices; indices once the arm is known
        self._locked = None
        self._goal = np.asarray(test.goal, dtype=float)[None]
        self._new_episode()
        super().__init__(random=random)

    def _new_episode(self):
        self.steps = 0
        self.still = 0
        self.outcome = ""
        self.postures, self.hands = [], []
        self.distance = self.min_distance = math.inf
        self._moved = False

    def _record(self, physics: arm_model.ArmPhysics) -> None:
        self.postures.append(physics.posture())
        self.hands.append(physics.hand_position())
        self.distance = float(hand_distances(self.hands[-1][None], self._goal)[0])
        self.min_distance = min(self.min_distance, self.distance)
        self.outcome = decide_outcomes([self.distance], [self.still], [self.steps], self.success_radius,
                                       self.max_steps)[0]

    def initialize_episode(self, physics: arm_model.ArmPhysics):
        check_test(self.test, physics.spec)
        if self.success_radius is None:
            self.success_radius = success_radius(physics)
        self._locked = locked_joint_indices(self.locked_joints, physics.spec)
        physics.moved_by_task = True
        physics.set_posture(self.test.start)
        physics.set_target(self.test.goal)
        self._new_episode()
        self._record(physics)
        if not self.outcome and locked_unreachable(physics, self.test.start, self.test.goal, self._locked,
                                                   self.success_radius):
            self.outcome = "unreachable"
        super().initialize_episode(physics)

    def action_spec(self, physics):
        m = self.max_action_deg
        return specs.BoundedArray(shape=(physics.spec.n_joints,), dtype=np.float64, minimum=-m, maximum=m,
                                  name="joint_change_deg")

    def before_step(self, action, physics: arm_model.ArmPhysics):
        action = getattr(action, "continuous_actions", action)
        change = np.clip(arm_model.finite_vector(action, physics.spec.n_joints, "action"), -self.max_action_deg,
                         self.max_action_deg)
        if self._locked:
            change[list(self._locked)] = 0.0  # the task never moves a locked joint
        self._moved = False
        if self.outcome:  # decided at the start (at its goal, or unreachable): nothing to do
            return
        if not change.any():
            self.outcome = "stalled"
            return
        before = physics.posture()
        physics.move(change, self.plant_mode)
        self.steps += 1
        moved = max(abs(a - b) for a, b in zip(physics.posture().tolist(), before.tolist()))  # on floats: 3x cheaper
        self.still = self.still + 1 if moved < STILL_DEG else 0
        self._moved = True

    def after_step(self, physics: arm_model.ArmPhysics):
        if self._moved:
            self._record(physics)
            self._moved = False
        super().after_step(physics)

    def get_observation(self, physics: arm_model.ArmPhysics):
        obs = collections.OrderedDict()
        obs["posture"] = physics.posture()
        obs["hand"] = physics.hand_position()
        obs["target"] = physics.target_position()
        obs["to_target"] = physics.hand_to_target()
        return obs

    def get_reward(self, physics):
        return float(rewards.tolerance(self.distance, bounds=(0.0, self.success_radius)))

    def get_termination(self, physics):
        if self.outcome == "timeout":
            return 1.0
        if self.outcome:
            return 0.0
        return None


# --------------------------------------------------------------------------------------------------
# registry


SUITE = containers.TaggedTasks()


@SUITE.add("paper")
def reach(test: ReachTest | int | None = None, plant_mode: str = "kinematic", max_steps: int = DEFAULT_MAX_STEPS,
          success_radius: float | None = None, physics: arm_model.ArmPhysics | None = None,
          arm: str | os.PathLike | None = None, locked_joints: arm_model.JointRefs = (),
          random: int | np.random.RandomState | None = None,
          environment_kwargs: dict | None = None) -> control.Environment:
    """The reaching environment for one test of an arm (``arm``: an MJCF path; None: the paper's).

    ``test``: a ReachTest, or an index into the arm's ``suite_tests(DEFAULT_TEST_BORDER)``, or None
    for its first. ``plant_mode``: 'kinematic' or 'dynamic' (``ArmPhysics.move``); either way one
    environment step is one control step. ``physics``: reuse one (e.g. across the tests of a suite;
    it is the arm then). ``success_radius``: default the arm's. ``locked_joints``: joint names or
    indices the task never moves (goals they put out of reach end 'unreachable').
    """
    physics = physics if physics is not None else arm_model.load_physics(
        arm_model.MODEL_PATH if arm is None else arm)
    if test is None or isinstance(test, (int, np.integer)):
        paper = arm_model.is_paper_arm(physics)
        test = suite_tests(DEFAULT_TEST_BORDER, None if paper else physics)[int(test or 0)]
    task = ReachTask(test, plant_mode=plant_mode, max_steps=max_steps, success_radius=success_radius,
                     locked_joints=locked_joints, random=random)
    return control.Environment(physics, task, **(environment_kwargs or {}))


#: The shipped 3-D arms, each registered as a task ``reach_<name>`` over its committed suite.
SHIPPED_ARMS = {"4dof": "arm_4dof.xml", "7dof": "arm_7dof.xml"}


def _shipped_arm_task(name: str, file_name: str):
    def task(test: ReachTest | int | None = None, **kwargs) -> control.Environment:
        return reach(test, arm=arm_model.model_path(file_name), **kwargs)
    task.__name__ = task.__qualname__ = f"reach_{name}"
    task.__doc__ = f"``reach`` on models/{file_name} (test index: into its committed 100-test suite)."
    return task


for _name, _file in SHIPPED_ARMS.items():
    SUITE.add("3d")(_shipped_arm_task(_name, _file))


def load(task_name: str = "reach", **kwargs) -> control.Environment:
    """Like ``dm_control.suite.load``: the environment of a registered task, keyword arguments passed on."""
    if task_name not in SUITE:
        raise ValueError(f"unknown task {task_name!r}; known: {sorted(SUITE)}")
    return SUITE[task_name](**kwargs)
