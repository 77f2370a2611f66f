"""Reaching with the planar arm as a dm_control task, and the paper's reaching tests (SPEC section 3).

- ``ReachTest``: one start posture (degrees) and one goal (hand xy).
- ``suite_tests(test_border)``: the paper's 78 tests; ``load_tests(path)`` / ``save_tests``: tests
  from / to JSON; ``random_tests(n, test_border, rng)``: random reachable ones.
- ``ReachTask``: a ``dm_control.suite.base.Task`` in the style of the suite's ``reacher.py``: the action
  is a joint change in degrees, the reward 1 within the success radius (0.05) of the goal, and the
  episode ends there (discount 0) or when the step budget is spent (discount 1).
- ``SUITE`` / ``load``: a tagged registry, so ``load('reach', test=..., mode='kinematic')`` gives a
  ``control.Environment`` that runs in any dm_env loop.

Choices where the paper is silent (parameters of ``reach``): the step budget (1000 steps; with 1.8
degree steps even the longest straight joint-space path between two postures takes under 200), and
in dynamic mode 250 physics steps (0.5 s) per control step, enough for the servos to settle on a
1.8 degree command.
"""

from __future__ import annotations

import collections
import itertools
import json
import math
from dataclasses import dataclass, field
import os
from pathlib import Path
from typing import Iterable

import numpy as np
from dm_control.rl import control
from dm_control.suite import base
from dm_control.utils import containers, rewards
from dm_env import specs

from tasks import arm

__all__ = [
    "SUCCESS_RADIUS",
    "MAX_ACTION_DEG",
    "DEFAULT_MAX_STEPS",
    "DEFAULT_TEST_BORDER",
    "DYNAMIC_SUB_STEPS",
    "ReachTest",
    "suite_tests",
    "load_tests",
    "save_tests",
    "random_tests",
    "ReachTask",
    "SUITE",
    "reach",
    "load",
]

#: The hand has reached the goal within this distance (paper section 4).
SUCCESS_RADIUS = 0.05
#: Largest joint change per step and joint, degrees: the paper's total step is 1.8 degrees.
MAX_ACTION_DEG = 1.8
DEFAULT_MAX_STEPS = 1000
#: The paper's trajectories (Figure 7) use test border 0.3.
DEFAULT_TEST_BORDER = 0.3
#: Physics steps (2 ms each) per control step in dynamic mode.
DYNAMIC_SUB_STEPS = 250

MODES = arm.MODES


# --------------------------------------------------------------------------------------------------
# tests


@dataclass(frozen=True, eq=False)
class ReachTest:
    """A reaching test: start posture (3,) in degrees, goal hand position (2,), its index in its list.

    ``goal_posture``: the posture whose hand position is the goal, where known (suite tests).
    """

    start: np.ndarray
    goal: np.ndarray
    index: int = 0
    goal_posture: np.ndarray | None = field(default=None)

    def __post_init__(self):
        for name, n in (("start", 3), ("goal", 2), ("goal_posture", 3)):
            value = getattr(self, name)
            if value is None:
                continue
            a = arm.finite_vector(value, n, f"test {self.index} {name}").copy()
            a.setflags(write=False)
            object.__setattr__(self, name, a)

    def to_json(self) -> dict:
        return {"start": self.start.tolist(), "goal": self.goal.tolist()}


def suite_tests(test_border: float = DEFAULT_TEST_BORDER) -> list[ReachTest]:
    """The paper's 78 tests (SPEC section 3) for a test border in [0, 0.5).

    Start postures: each joint at the low end, centre or high end of its range shrunk by the border
    (27). Goals: MuJoCo's hand positions at the all-low, all-centre and all-high postures (3). Each
    goal is tested from the 26 starts other than its own posture. Order: goal-major (low, centre,
    high goal), then starts in (shoulder, elbow, wrist) level order, shoulder slowest.
    """
    lo, hi = arm.shrink_ranges(test_border).T
    levels = np.stack([lo, (lo + hi) / 2, hi])  # (level, joint)
    goals = arm.hand_positions(levels)  # row l: every joint at level l
    tests = []
    for g in range(3):
        for lv in itertools.product(range(3), repeat=3):
            if lv == (g, g, g):
                continue
            start = levels[list(lv), [0, 1, 2]]
            tests.append(ReachTest(start, goals[g], len(tests), levels[g]))
    return tests


def _check_goal(goal: np.ndarray, where: str, success_radius: float) -> None:
    """Refuses goals no run could reach.

    Rule: farther than 3.6 (the stretched arm) from the base, or no posture inside the joint ranges
    brings the hand within ``success_radius`` of it (``arm.closest_posture``).
    """
    r = float(np.hypot(*goal))
    if r > arm.REACH + 1e-9:  # slack for round-off: 1.4 + 1.4 + 0.8 is 3.5999999999999996 in floats
        raise ValueError(f"{where}: goal {goal.tolist()} is {r:.4g} from the base, beyond the arm's reach {arm.REACH:g}")
    _, dist = arm.closest_posture(goal)
    if dist > success_radius:
        raise ValueError(f"{where}: goal {goal.tolist()} is unreachable within the joint ranges: the hand "
                         f"gets no closer than {dist:.4g} (success radius {success_radius:g})")


def load_tests(path: str | os.PathLike, success_radius: float = SUCCESS_RADIUS) -> list[ReachTest]:
    """Tests from a JSON list of {"start": [shoulder, elbow, wrist] degrees, "goal": [x, y]}.

    Refused with ValueError naming the test index and the problem: not JSON, not a non-empty list of
    such objects (other keys are refused too, to catch typos), non-numbers or NaN/infinity, a start
    outside the joint ranges, an unreachable goal (see ``_check_goal``), or a start whose hand is
    already within ``success_radius`` of the goal (nothing to do; path efficiency undefined).
    """
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"tests file not found: {path}")
    try:
        data = json.loads(path.read_text())
    except (json.JSONDecodeError, UnicodeDecodeError) as e:
        raise ValueError(f"{path}: not valid JSON: {e}") from None
    if not isinstance(data, list) or not data:
        raise ValueError(f"{path}: expected a non-empty JSON list of tests, got {type(data).__name__}"
                         + (" (empty)" if data == [] else ""))
    tests = []
    for i, entry in enumerate(data):
        where = f"{path}: test {i}"
        if not isinstance(entry, dict) or set(entry) != {"start", "goal"}:
            keys = sorted(entry) if isinstance(entry, dict) else type(entry).__name__
            raise ValueError(f"{where}: expected an object with keys 'start' and 'goal', got {keys}")
        for key, n in (("start", 3), ("goal", 2)):
            v = entry[key]
            if (not isinstance(v, list) or len(v) != n
                    or not all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in v)):
                raise ValueError(f"{where}: '{key}' must be a list of {n} numbers, got {v!r}")
            if not all(math.isfinite(x) for x in v):
                raise ValueError(f"{where}: '{key}' contains NaN or infinity: {v}")
        start = arm.validate_posture(entry["start"], name=f"{where} start")
        goal = np.asarray(entry["goal"], dtype=float)
        _check_goal(goal, where, success_radius)
        gap = float(np.linalg.norm(arm.hand_positions(start[None])[0] - goal))
        if gap <= success_radius:
            raise ValueError(f"{where}: the start posture's hand is already within {success_radius:g} "
                             f"of the goal (distance {gap:.4g})")
        tests.append(ReachTest(start, goal, i))
    return tests


def save_tests(tests: Iterable[ReachTest], path: str | os.PathLike) -> None:
    """Writes tests in the format ``load_tests`` reads."""
    Path(path).write_text(json.dumps([t.to_json() for t in tests], indent=1) + "\n")


def random_tests(n: int, test_border: float, rng: np.random.Generator,
                 success_radius: float = SUCCESS_RADIUS) -> list[ReachTest]:
    """n random tests: starts uniform inside the ranges shrunk by ``test_border``; goals the (MuJoCo)
    hand positions of other uniform postures inside the border, so always reachable. Pairs whose start
    hand is already within ``success_radius`` of the goal are drawn again."""
    if not isinstance(rng, np.random.Generator):
        raise TypeError(f"rng must be a numpy Generator, got {type(rng).__name__}")
    lo, hi = arm.shrink_ranges(test_border).T
    tests = []
    while len(tests) < n:
        m = n - len(tests)
        starts = rng.uniform(lo, hi, size=(m, 3))
        goal_postures = rng.uniform(lo, hi, size=(m, 3))
        goals = arm.hand_positions(goal_postures)
        gaps = np.linalg.norm(arm.hand_positions(starts) - goals, axis=1)
        for s, g, gp in zip(starts[gaps > success_radius], goals[gaps > success_radius],
                            goal_postures[gaps > success_radius]):
            tests.append(ReachTest(s, g, len(tests), gp))
    return tests


# --------------------------------------------------------------------------------------------------
# the dm_control task


class ReachTask(base.Task):
    """Move the hand from the test's start posture to within ``success_radius`` of its goal.

    Action: joint change (shoulder, elbow, wrist) in degrees, each clipped to +-``max_action_deg``;
    the wanted posture (current + change) is clipped to the joint ranges. Kinematic mode sets it
    directly; dynamic mode gives it to the position servos, which the environment then simulates.
    Reward 1 inside the success radius, else 0; the episode ends with discount 0 on success, or
    discount 1 after ``max_steps`` steps.
    """

    def __init__(self, test: ReachTest, mode: str = "kinematic", max_steps: int = DEFAULT_MAX_STEPS,
                 success_radius: float = SUCCESS_RADIUS, max_action_deg: float = MAX_ACTION_DEG,
                 random=None):
        if mode not in MODES:
            raise ValueError(f"mode must be one of {MODES}, got {mode!r}")
        if not isinstance(test, ReachTest):
            raise TypeError(f"test must be a ReachTest, got {type(test).__name__}")
        self.test = test
        self.mode = mode
        self.max_steps = int(max_steps)
        self.success_radius = float(success_radius)
        self.max_action_deg = float(max_action_deg)
        self.steps = 0
        super().__init__(random=random)

    def initialize_episode(self, physics: arm.ArmPhysics):
        physics.kinematic = self.mode == "kinematic"
        physics.set_posture(self.test.start)
        physics.set_target(self.test.goal)
        self.steps = 0
        super().initialize_episode(physics)

    def action_spec(self, physics):
        m = self.max_action_deg
        return specs.BoundedArray(shape=(3,), dtype=np.float64, minimum=-m, maximum=m,
                                  name="joint_change_deg")

    def before_step(self, action, physics: arm.ArmPhysics):
        action = getattr(action, "continuous_actions", action)
        change = np.clip(arm.finite_vector(action, 3, "action"), -self.max_action_deg, self.max_action_deg)
        ranges = physics.joint_ranges_deg()
        wanted = np.clip(physics.posture() + change, ranges[:, 0], ranges[:, 1])
        if self.mode == "kinematic":
            physics.set_posture(wanted)
        else:
            physics.command_posture(wanted)
        self.steps += 1

    def get_observation(self, physics: arm.ArmPhysics):
        obs = collections.OrderedDict()
        obs["posture"] = physics.posture()
        obs["hand"] = physics.hand_position()
        obs["target"] = physics.target_position()
        obs["to_target"] = physics.hand_to_target()
        return obs

    def distance(self, physics: arm.ArmPhysics) -> float:
        return float(np.linalg.norm(physics.hand_to_target()))

    def get_reward(self, physics):
        return float(rewards.tolerance(self.distance(physics), bounds=(0.0, self.success_radius)))

    def get_termination(self, physics):
        if self.distance(physics) <= self.success_radius:
            return 0.0
        if self.steps >= self.max_steps:
            return 1.0
        return None


# --------------------------------------------------------------------------------------------------
# registry


SUITE = containers.TaggedTasks()


@SUITE.add("paper")
def reach(test: ReachTest | int | None = None, mode: str = "kinematic", max_steps: int = DEFAULT_MAX_STEPS,
          success_radius: float = SUCCESS_RADIUS, physics: arm.ArmPhysics | None = None,
          random: int | np.random.RandomState | None = None,
          environment_kwargs: dict | None = None) -> control.Environment:
    """The reaching environment for one test.

    ``test``: a ReachTest, or an index into ``suite_tests(DEFAULT_TEST_BORDER)``, or None for its first.
    ``mode``: 'kinematic' (one bookkeeping physics step per control step) or 'dynamic'
    (``DYNAMIC_SUB_STEPS`` simulated steps per control step).
    """
    if test is None or isinstance(test, (int, np.integer)):
        test = suite_tests(DEFAULT_TEST_BORDER)[int(test or 0)]
    physics = physics if physics is not None else arm.load_physics()
    task = ReachTask(test, mode=mode, max_steps=max_steps, success_radius=success_radius, random=random)
    kwargs = {"n_sub_steps": 1 if mode == "kinematic" else DYNAMIC_SUB_STEPS, **(environment_kwargs or {})}
    return control.Environment(physics, task, **kwargs)


def load(task_name: str = "reach", **kwargs) -> control.Environment:
    """Like ``dm_control.suite.load``: the environment of a registered task, keyword arguments passed on."""
    if task_name not in SUITE:
        raise ValueError(f"unknown task {task_name!r}; known: {sorted(SUITE)}")
    return SUITE[task_name](**kwargs)
