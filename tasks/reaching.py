"""Reaching with the planar arm as a dm_control task, and the paper's reaching tests (SPEC section 3).

- ``ReachTest``: one start posture (degrees) and one goal (hand xy).
- ``suite_tests(test_border)``: the paper's 78 tests; ``load_tests(path)`` / ``save_tests``: tests
  from / to JSON; ``random_tests(n, test_border, rng)``: random reachable ones.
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
    "STALL_STEPS",
    "OUTCOMES",
    "PLANT_MODES",
    "hand_distances",
    "decide_outcomes",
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
#: The arm has not moved for this many steps in a row: 'stalled'.
STALL_STEPS = 3
#: Joint change (degrees) below which a step counts as no movement.
STILL_DEG = 1e-9
OUTCOMES = ("reached", "timeout", "stalled", "no_model")
PLANT_MODES = arm.PLANT_MODES


# --------------------------------------------------------------------------------------------------
# the rules of an episode, on arrays (one row per episode), for the task and the batched engine


def hand_distances(hands: np.ndarray, goals: np.ndarray) -> np.ndarray:
    """|hand - goal| per row of (n, 2) arrays, written out so that every engine gets the same bits."""
    d = hands - goals
    return np.sqrt(d[:, 0] * d[:, 0] + d[:, 1] * d[:, 1])


def decide_outcomes(distance, still, steps, success_radius: float, max_steps: int) -> np.ndarray:
    """The outcome of each episode after a step (or at the start), '' while it runs: 'reached' within
    the radius, else 'stalled' after ``STALL_STEPS`` still steps, else 'timeout' once ``max_steps``
    steps are spent. ``distance``, ``still`` (steps in a row without movement) and ``steps``: (n,)."""
    distance, still, steps = np.asarray(distance), np.asarray(still), np.asarray(steps)
    return np.where(distance <= success_radius, "reached",
                    np.where(still >= STALL_STEPS, "stalled",
                             np.where(steps >= max_steps, "timeout", ""))).astype(object)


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


def closest_distances(goals_xy, n_candidates: int = 16, iterations: int = 60, chunk: int = 4096,
                      stop_below: float | None = None) -> np.ndarray:
    """``arm.closest_posture``'s distance for each of n goals (n, 2) at once: the same method (the
    ``n_candidates`` nearest grid postures, found with a k-d tree, each refined by the same clipped
    Levenberg-Marquardt steps), all candidates of ``chunk`` goals refined side by side.
    ``stop_below``: a goal whose hand is already that close stops being refined (its distance is
    then only known to be <= ``stop_below``: enough to tell reachable goals, and 100,000 goals take
    seconds)."""
    from scipy.spatial import cKDTree

    goals = np.asarray(goals_xy, dtype=float).reshape(-1, 2)
    grid, hands = arm._posture_grid()
    tree = _grid_tree(cKDTree, hands)
    k = min(n_candidates, len(grid))
    lo, hi = np.radians(arm.JOINT_RANGES_DEG).T
    stop = -1.0 if stop_below is None else float(stop_below) ** 2
    out = np.empty(len(goals))
    for start in range(0, len(goals), chunk):
        g = goals[start:start + chunk]
        _, idx = tree.query(g, k=k)
        q = np.radians(grid[np.asarray(idx).reshape(len(g), k)])          # (n, k, 3)
        target = np.broadcast_to(g[:, None, :], q.shape[:2] + (2,))
        e = target - arm.forward_kinematics(np.degrees(q).reshape(-1, 3)).reshape(q.shape[:2] + (2,))
        cost = np.sum(e * e, axis=2)
        lam = np.full(cost.shape, 1e-3)
        best = cost.min(axis=1)
        active = np.flatnonzero(best > stop)
        for _ in range(iterations):
            if not active.size:
                break
            qa, ea, ca, la, ta = q[active], e[active], cost[active], lam[active], target[active]
            shape = qa.shape
            qf, ef = qa.reshape(-1, 3), ea.reshape(-1, 2)
            J = arm.analytic_jacobian(np.degrees(qf))
            grad = np.einsum("kij,ki->kj", J, ef)
            pressed = ((qf <= lo) & (grad < 0)) | ((qf >= hi) & (grad > 0))
            J = J * ~pressed[:, None, :]
            A = J @ np.swapaxes(J, 1, 2) + la.reshape(-1)[:, None, None] * np.eye(2)
            step = np.einsum("kji,kj->ki", J, np.linalg.solve(A, ef[..., None])[..., 0])
            q_new = np.clip(qf + step, lo, hi).reshape(shape)
            e_new = ta - arm.forward_kinematics(np.degrees(q_new).reshape(-1, 3)).reshape(ta.shape)
            c_new = np.sum(e_new * e_new, axis=2)
            better = c_new < ca
            qa[better], ea[better], ca[better] = q_new[better], e_new[better], c_new[better]
            la = np.where(better, np.maximum(la * 0.3, 1e-9), np.minimum(la * 10.0, 1e6))
            q[active], e[active], cost[active], lam[active] = qa, ea, ca, la
            best[active] = ca.min(axis=1)
            active = active[best[active] > stop]
        out[start:start + len(g)] = np.sqrt(best)
    return out


_TREE = []


def _grid_tree(cKDTree, hands):
    if not _TREE:
        _TREE.append(cKDTree(hands))
    return _TREE[0]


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
        data = json.loads(path.read_text(), object_pairs_hook=_unique_keys(path))
    except (json.JSONDecodeError, UnicodeDecodeError) as e:
        raise ValueError(f"{path}: not valid JSON: {e}") from None
    if not isinstance(data, list) or not data:
        raise ValueError(f"{path}: expected a non-empty JSON list of tests, got {type(data).__name__}"
                         + (" (empty)" if data == [] else ""))
    # the checks of each test, in the order of the tests, in blocks of LOAD_BLOCK tests at once
    # (vectorised: 100,000 tests in seconds); the first test that fails any check is named
    starts, goals = np.empty((len(data), 3)), np.empty((len(data), 2))
    for i, entry in enumerate(data):
        message = _entry_error(entry)
        if message is None:
            starts[i], goals[i] = entry["start"], entry["goal"]
        if message is not None or (i + 1) % LOAD_BLOCK == 0 or i == len(data) - 1:
            block0 = i - i % LOAD_BLOCK
            stop = i if message is not None else i + 1
            _check_block(path, starts, goals, block0, stop, success_radius)
            if message is not None:
                raise ValueError(f"{path}: test {i}: {message}")
    starts = np.clip(starts, arm.JOINT_RANGES_DEG[:, 0], arm.JOINT_RANGES_DEG[:, 1])
    return [ReachTest(starts[i], goals[i], i) for i in range(len(data))]


#: Tests checked at once by ``load_tests``.
LOAD_BLOCK = 4096


def _unique_keys(where):
    def hook(pairs):
        if len(pairs) > 1 and len({k for k, _ in pairs}) < len(pairs):
            seen = set()
            dup = next(k for k, _ in pairs if k in seen or seen.add(k))
            raise ValueError(f"{where}: duplicate key {dup!r} in a JSON object")
        return dict(pairs)
    return hook


def _entry_error(entry) -> str | None:
    """What is wrong with one test's JSON structure, or None."""
    if not isinstance(entry, dict) or len(entry) != 2 or "start" not in entry or "goal" not in entry:
        keys = sorted(entry) if isinstance(entry, dict) else type(entry).__name__
        return f"expected an object with keys 'start' and 'goal', got {keys}"
    for key, n in (("start", 3), ("goal", 2)):
        v = entry[key]
        if (type(v) is not list or len(v) != n
                or not all(type(x) in (int, float) for x in v)):
            return f"'{key}' must be a list of {n} numbers, got {v!r}"
        if not all(math.isfinite(x) for x in v):
            return f"'{key}' contains NaN or infinity: {v}"
    return None


def _check_block(path, starts, goals, lo_row: int, hi_row: int, success_radius: float) -> None:
    """The numeric checks of tests ``lo_row:hi_row`` (start in range, goal in reach and reachable,
    start not already at the goal); ValueError naming the first test that fails one."""
    if hi_row <= lo_row:
        return
    S, G = starts[lo_row:hi_row], goals[lo_row:hi_row]
    lo, hi = arm.JOINT_RANGES_DEG[:, 0], arm.JOINT_RANGES_DEG[:, 1]
    slack = arm._RANGE_SLACK_DEG
    out_of_range = (S < lo - slack) | (S > hi + slack)
    r = np.hypot(G[:, 0], G[:, 1])
    too_far = r > arm.REACH + 1e-9  # slack for round-off: 1.4 + 1.4 + 0.8 is 3.5999999999999996
    ok = ~out_of_range.any(axis=1) & ~too_far
    dist = np.zeros(len(S))
    if ok.any():
        dist[ok] = closest_distances(G[ok], stop_below=success_radius)
    unreachable = ok & (dist > success_radius)
    gap = np.full(len(S), np.inf)
    fine = ok & ~unreachable
    if fine.any():
        gap[fine] = np.linalg.norm(arm.hand_positions(np.clip(S[fine], lo, hi)) - G[fine], axis=1)
    at_goal = fine & (gap <= success_radius)
    bad = np.flatnonzero(out_of_range.any(axis=1) | too_far | unreachable | at_goal)
    if not bad.size:
        return
    j = int(bad[0])
    where, goal = f"{path}: test {lo_row + j}", G[j]
    if out_of_range[j].any():
        k = int(np.flatnonzero(out_of_range[j])[0])
        raise ValueError(f"{where} start: {arm.JOINT_NAMES[k]} angle {S[j, k]:g} degrees is outside its "
                         f"range [{lo[k]:g}, {hi[k]:g}]")
    if too_far[j]:
        raise ValueError(f"{where}: goal {goal.tolist()} is {r[j]:.4g} from the base, beyond the arm's "
                         f"reach {arm.REACH:g}")
    if unreachable[j]:
        raise ValueError(f"{where}: goal {goal.tolist()} is unreachable within the joint ranges: the hand "
                         f"gets no closer than {dist[j]:.4g} (success radius {success_radius:g})")
    raise ValueError(f"{where}: the start posture's hand is already within {success_radius:g} "
                     f"of the goal (distance {gap[j]:.4g})")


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
    """Move the hand from the test's start posture to within ``success_radius`` of its goal (see the
    module docstring for the rules). After an episode: ``outcome``, ``steps``, ``postures`` and
    ``hands`` (the trajectory, row 0 the start), ``min_distance``.
    """

    def __init__(self, test: ReachTest, plant_mode: str = "kinematic", max_steps: int = DEFAULT_MAX_STEPS,
                 success_radius: float = SUCCESS_RADIUS, max_action_deg: float = MAX_ACTION_DEG,
                 random=None):
        if plant_mode not in PLANT_MODES:
            raise ValueError(f"plant_mode must be one of {PLANT_MODES}, got {plant_mode!r}")
        if not isinstance(test, ReachTest):
            raise TypeError(f"test must be a ReachTest, got {type(test).__name__}")
        max_steps = int(max_steps)
        if max_steps < 0:
            raise ValueError(f"max_steps must be >= 0, got {max_steps}")
        if not (math.isfinite(success_radius) and success_radius >= 0):
            raise ValueError(f"success_radius must be a non-negative number, got {success_radius!r}")
        self.test = test
        self.plant_mode = plant_mode
        self.max_steps = max_steps
        self.success_radius = float(success_radius)
        self.max_action_deg = float(max_action_deg)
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

    def _record(self, physics: arm.ArmPhysics) -> None:
        self.postures.append(physics.posture())
        self.hands.append(physics.hand_position())
        self.distance = float(hand_distances(self.hands[-1][None], self._goal)[0])
        self.min_distance = min(self.min_distance, self.distance)
        self.outcome = decide_outcomes([self.distance], [self.still], [self.steps], self.success_radius,
                                       self.max_steps)[0]

    def initialize_episode(self, physics: arm.ArmPhysics):
        physics.moved_by_task = True
        physics.set_posture(self.test.start)
        physics.set_target(self.test.goal)
        self._new_episode()
        self._record(physics)
        super().initialize_episode(physics)

    def action_spec(self, physics):
        m = self.max_action_deg
        return specs.BoundedArray(shape=(3,), dtype=np.float64, minimum=-m, maximum=m,
                                  name="joint_change_deg")

    def before_step(self, action, physics: arm.ArmPhysics):
        action = getattr(action, "continuous_actions", action)
        change = np.clip(arm.finite_vector(action, 3, "action"), -self.max_action_deg, self.max_action_deg)
        self._moved = False
        if self.outcome:  # decided at the start (a test that starts at its goal): nothing to do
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

    def after_step(self, physics: arm.ArmPhysics):
        if self._moved:
            self._record(physics)
            self._moved = False
        super().after_step(physics)

    def get_observation(self, physics: arm.ArmPhysics):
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
          success_radius: float = SUCCESS_RADIUS, physics: arm.ArmPhysics | None = None,
          random: int | np.random.RandomState | None = None,
          environment_kwargs: dict | None = None) -> control.Environment:
    """The reaching environment for one test.

    ``test``: a ReachTest, or an index into ``suite_tests(DEFAULT_TEST_BORDER)``, or None for its first.
    ``plant_mode``: 'kinematic' or 'dynamic' (``ArmPhysics.move``); either way one environment step
    is one control step. ``physics``: reuse one (e.g. across the tests of a suite).
    """
    if test is None or isinstance(test, (int, np.integer)):
        test = suite_tests(DEFAULT_TEST_BORDER)[int(test or 0)]
    physics = physics if physics is not None else arm.load_physics()
    task = ReachTask(test, plant_mode=plant_mode, max_steps=max_steps, success_radius=success_radius,
                     random=random)
    return control.Environment(physics, task, **(environment_kwargs or {}))


def load(task_name: str = "reach", **kwargs) -> control.Environment:
    """Like ``dm_control.suite.load``: the environment of a registered task, keyword arguments passed on."""
    if task_name not in SUITE:
        raise ValueError(f"unknown task {task_name!r}; known: {sorted(SUITE)}")
    return SUITE[task_name](**kwargs)
