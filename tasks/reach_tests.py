"""The reaching tests (SPEC section 3) of any arm: what a test is, each arm's standard suite, random
tests, the tests JSON format, and the success radius that goes with an arm.

Any arm of the testbed's convention (``tasks.arm_spec``): every function takes ``arm`` (None: the
paper's planar arm; an MJCF path; or an ``ArmPhysics``). A posture has the arm's n joint angles
(degrees), a goal its d hand coordinates (2 in the plane, 3 in space).

- ``ReachTest``: one start posture and one goal (and the goal's posture where known).
- ``suite_tests(test_border, arm)``: an arm's standard suite: the paper's 78 tests for the paper's arm;
  for any other arm 100 random tests drawn with seed ``SUITE_SEED`` (``random_tests``), read from the
  committed file ``models/<arm>.tests.json`` where one exists for that border (the shipped 3-D arms at
  0.3; a test checks the file is what the generator gives).
- ``load_tests(path, arm)`` / ``save_tests``: tests from / to JSON, validated test by test;
  ``random_tests(n, test_border, rng, arm=...)``: random reachable ones.
- ``success_radius(arm)``: 0.05 for the paper's arm, scaled by reach for others.

``tasks.reaching`` (the dm_control task) re-exports these names, as the suite's domains do.
"""

from __future__ import annotations

import itertools
import json
import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Iterable

import numpy as np
from numpy.typing import ArrayLike

from tasks import paper_arm, reachability
from tasks.arm_spec import ArmSpec
from tasks.physics import ArmLike, arm_physics, control_ranges, hand_positions
from tasks.postures import RANGE_SLACK_DEG, finite_vector, shrink_ranges
from xcsf._files import unique_keys_hook

__all__ = [
    "SUCCESS_RADIUS",
    "DEFAULT_TEST_BORDER",
    "SUITE_SEED",
    "SUITE_SIZE",
    "success_radius",
    "success_radius_or_default",
    "ReachTest",
    "check_test",
    "suite_tests",
    "level_tests",
    "suite_file",
    "write_suite",
    "closest_distances",
    "load_tests",
    "save_tests",
    "random_tests",
]

#: The hand has reached the goal within this distance (paper section 4).
SUCCESS_RADIUS = 0.05
#: The paper's trajectories (Figure 7) use test border 0.3.
DEFAULT_TEST_BORDER = 0.3
#: The seed and size of the random tests of an arm's standard suite (``suite_tests``).
SUITE_SEED = 0
SUITE_SIZE = 100


def success_radius(arm: ArmLike = None) -> float:
    """The default success radius of an arm: ``SUCCESS_RADIUS`` (0.05) for the paper's arm, scaled
    by reach for others (``ArmSpec.scaled``: 0.0092 m for the shipped 3-D arms, reach 0.66 m)."""
    return arm_physics(arm).spec.scaled(SUCCESS_RADIUS)


@dataclass(frozen=True, eq=False)
class ReachTest:
    """A reaching test: start posture (n,) in degrees, goal hand position (d,), its index in its list.

    ``goal_posture``: the posture whose hand position is the goal, where known (suite tests). The
    lengths are checked against an arm where the test meets one (``check_test``).
    """

    start: np.ndarray
    goal: np.ndarray
    index: int = 0
    goal_posture: np.ndarray | None = field(default=None)

    def __post_init__(self):
        n = int(np.size(self.start))
        for name, size in (("start", n), ("goal", np.size(self.goal)), ("goal_posture", n)):
            value = getattr(self, name)
            if value is None:
                continue
            a = finite_vector(value, int(size), f"test {self.index} {name}").copy()
            a.setflags(write=False)
            object.__setattr__(self, name, a)
        if n < 1 or self.goal.shape[0] not in (2, 3):
            raise ValueError(f"test {self.index}: start must hold at least one joint angle and goal 2 or 3 "
                             f"coordinates, got {n} and {self.goal.shape[0]}")

    def to_json(self) -> dict:
        out = {"start": self.start.tolist(), "goal": self.goal.tolist()}
        if self.goal_posture is not None:
            out["goal_posture"] = self.goal_posture.tolist()
        return out


def check_test(test: ReachTest, spec: ArmSpec) -> None:
    """ValueError unless the test's start has the arm's joints and its goal the arm's hand space."""
    if test.start.shape[0] != spec.n_joints:
        raise ValueError(f"test {test.index}: start has {test.start.shape[0]} joint angles, but the arm is "
                         f"{spec.describe()}")
    if test.goal.shape[0] != spec.hand_dims:
        raise ValueError(f"test {test.index}: goal has {test.goal.shape[0]} coordinates, but the arm is "
                         f"{spec.describe()} (goals [x, y{', z' if spec.hand_dims == 3 else ''}])")


def suite_tests(test_border: float = DEFAULT_TEST_BORDER, arm: ArmLike = None) -> list[ReachTest]:
    """An arm's standard suite at a test border in [0, 0.5) (``arm``: None for the paper's arm).

    The paper's arm: the 78 tests of SPEC section 3. Start postures: each joint at the low end,
    centre or high end of its range shrunk by the border (27). Goals: MuJoCo's hand positions at
    the all-low, all-centre and all-high postures (3). Each goal is tested from the 26 starts other
    than its own posture. Order: goal-major (low, centre, high goal), then starts in (shoulder,
    elbow, wrist) level order, shoulder slowest.

    Any other arm: ``random_tests(SUITE_SIZE, test_border, default_rng(SUITE_SEED), arm=...)``, read
    from the committed ``<arm>.tests.json`` beside the arm's file where it exists (written for test
    border 0.3 and the file's default choices: ``write_suite``).
    """
    physics = arm_physics(arm)
    spec = physics.spec
    if not paper_arm.is_paper_arm(spec):
        committed = suite_file(spec.path)
        defaults = spec.chosen_hand is None and spec.chosen_joints is None and not spec.joint_ranges
        if test_border == DEFAULT_TEST_BORDER and committed.is_file() and defaults:
            return load_tests(committed, arm=physics)
        return random_tests(SUITE_SIZE, test_border, np.random.default_rng(SUITE_SEED), arm=physics)
    return level_tests(test_border, physics)


def level_tests(test_border: float = DEFAULT_TEST_BORDER, arm: ArmLike = None) -> list[ReachTest]:
    """The paper's suite built on any arm (the paper's arm: its 78 tests, ``suite_tests``): starts
    with each joint at the low end, centre or high end of its range shrunk by the border (3^n);
    goals the arm's own hand at the all-low, all-centre and all-high postures, each from the starts
    other than its own posture; goal-major, starts with the first joint slowest. For the paper's
    arm with a changed body (``tasks.adapt``): the same tests, the goals where that body's hand is."""
    physics = arm_physics(arm)
    n = physics.spec.n_joints
    lo, hi = shrink_ranges(test_border, control_ranges(physics)).T
    levels = np.stack([lo, (lo + hi) / 2, hi])  # (level, joint)
    goals = hand_positions(levels, physics)  # row l: every joint at level l
    tests = []
    for g in range(3):
        for lv in itertools.product(range(3), repeat=n):
            if lv == (g,) * n:
                continue
            start = levels[list(lv), list(range(n))]
            tests.append(ReachTest(start, goals[g], len(tests), levels[g]))
    return tests


def suite_file(arm_path: str | os.PathLike) -> Path:
    """Where an arm's committed suite lives: ``<arm file without .xml>.tests.json`` beside it."""
    arm_path = Path(arm_path)
    return arm_path.with_name(arm_path.stem + ".tests.json")


def write_suite(arm_path: str | os.PathLike, path: str | os.PathLike | None = None) -> Path:
    """Writes an arm's standard suite at test border 0.3 (``suite_tests``' generator) to ``path``
    (default: ``suite_file``); returns the path. How the shipped suites were made."""
    physics = arm_physics(arm_path)
    tests = random_tests(SUITE_SIZE, DEFAULT_TEST_BORDER, np.random.default_rng(SUITE_SEED), arm=physics)
    path = suite_file(arm_path) if path is None else Path(path)
    save_tests(tests, path)
    return path


def closest_distances(goals: ArrayLike, stop_below: float | None = None, arm: ArmLike = None) -> np.ndarray:
    """``reachability.closest_postures``' distances for goals (k, d): how close the arm's hand can come."""
    return reachability.closest_postures(goals, arm, stop_below=stop_below)[1]


def load_tests(path: str | os.PathLike, success_radius: float | None = None, arm: ArmLike = None) -> list[ReachTest]:
    """Tests from a JSON list of {"start": [n joint angles, degrees], "goal": [d coordinates]} (an
    optional "goal_posture": [n angles] too) for the arm (None: the paper's, n = 3 and goals [x, y]).

    Refused with ValueError naming the test index and the problem: not JSON, not a non-empty list of
    such objects (other keys are refused too, to catch typos), lists of the wrong length for the arm,
    non-numbers or NaN/infinity, a start outside the joint ranges, a goal beyond the arm's reach or
    unreachable within the joint ranges (``reachability``), or a start whose hand is already within
    ``success_radius`` (default: the arm's) of the goal (nothing to do; path efficiency undefined).
    """
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"tests file not found: {path}")
    physics = arm_physics(arm)
    spec = physics.spec
    radius = success_radius_or_default(success_radius, physics)
    try:
        data = json.loads(path.read_text(), object_pairs_hook=unique_keys_hook(path))
    except (json.JSONDecodeError, UnicodeDecodeError) as e:
        raise ValueError(f"{path}: not valid JSON: {e}") from None
    if not isinstance(data, list) or not data:
        raise ValueError(f"{path}: expected a non-empty JSON list of tests, got {type(data).__name__}"
                         + (" (empty)" if data == [] else ""))
    # the checks of each test, in the order of the tests, in blocks of LOAD_BLOCK tests at once
    # (vectorised: 100,000 tests in seconds); the first test that fails any check is named
    n, dims = spec.n_joints, spec.hand_dims
    starts, goals = np.empty((len(data), n)), np.empty((len(data), dims))
    goal_postures = [None] * len(data)
    for i, entry in enumerate(data):
        message = _entry_error(entry, spec)
        if message is None:
            starts[i], goals[i] = entry["start"], entry["goal"]
            goal_postures[i] = entry.get("goal_posture")
        if message is not None or (i + 1) % LOAD_BLOCK == 0 or i == len(data) - 1:
            block0 = i - i % LOAD_BLOCK
            stop = i if message is not None else i + 1
            _check_block(path, starts, goals, block0, stop, radius, arm, physics)
            if message is not None:
                raise ValueError(f"{path}: test {i}: {message}")
    ranges = control_ranges(physics)
    starts = np.clip(starts, ranges[:, 0], ranges[:, 1])
    return [ReachTest(starts[i], goals[i], i, goal_postures[i]) for i in range(len(data))]


def success_radius_or_default(radius: float | None, arm: ArmLike = None) -> float:
    """``radius`` if given, else the arm's default (``success_radius``)."""
    return success_radius(arm) if radius is None else float(radius)


#: Tests checked at once by ``load_tests``.
LOAD_BLOCK = 4096


def _entry_error(entry, spec: ArmSpec) -> str | None:
    """What is wrong with one test's JSON structure for the arm, or None."""
    if (not isinstance(entry, dict) or "start" not in entry or "goal" not in entry
            or not set(entry) <= {"start", "goal", "goal_posture"}):
        keys = sorted(entry) if isinstance(entry, dict) else type(entry).__name__
        return f"expected an object with keys 'start' and 'goal' (and optionally 'goal_posture'), got {keys}"
    joints = f"{spec.n_joints} joint angles in degrees ({', '.join(spec.joint_names)})"
    for key, size, what in (("start", spec.n_joints, joints), ("goal", spec.hand_dims,
                                                                f"{spec.hand_dims} hand coordinates"),
                            ("goal_posture", spec.n_joints, joints)):
        if key not in entry:
            continue
        v = entry[key]
        if type(v) is not list or not all(type(x) in (int, float) for x in v):
            return f"'{key}' must be a list of {what}, got {v!r}"
        if len(v) != size:
            return f"'{key}' must be a list of {what} for the arm {spec.path.name}, got {len(v)} numbers"
        if not all(math.isfinite(x) for x in v):
            return f"'{key}' contains NaN or infinity: {v}"
    return None


def _check_block(path, starts, goals, lo_row: int, hi_row: int, success_radius: float, arm, physics) -> None:
    """The numeric checks of tests ``lo_row:hi_row`` (start in range, goal in reach and reachable,
    start not already at the goal); ValueError naming the first test that fails one."""
    if hi_row <= lo_row:
        return
    S, G = starts[lo_row:hi_row], goals[lo_row:hi_row]
    ranges = control_ranges(physics)
    lo, hi = ranges[:, 0], ranges[:, 1]
    spec = physics.spec
    slack = RANGE_SLACK_DEG
    out_of_range = (S < lo - slack) | (S > hi + slack)
    r = np.linalg.norm(G - spec.anchors[0, :spec.hand_dims], axis=1)  # from the first joint
    reach = spec.reach
    too_far = r > reach + 1e-9  # slack for round-off: 1.4 + 1.4 + 0.8 is 3.5999999999999996
    ok = ~out_of_range.any(axis=1) & ~too_far
    dist = np.zeros(len(S))
    if ok.any():
        dist[ok] = closest_distances(G[ok], stop_below=success_radius, arm=arm)
    unreachable = ok & (dist > success_radius)
    gap = np.full(len(S), np.inf)
    fine = ok & ~unreachable
    if fine.any():
        gap[fine] = np.linalg.norm(hand_positions(np.clip(S[fine], lo, hi), physics) - G[fine], axis=1)
    at_goal = fine & (gap <= success_radius)
    bad = np.flatnonzero(out_of_range.any(axis=1) | too_far | unreachable | at_goal)
    if not bad.size:
        return
    j = int(bad[0])
    where, goal = f"{path}: test {lo_row + j}", G[j]
    if out_of_range[j].any():
        k = int(np.flatnonzero(out_of_range[j])[0])
        raise ValueError(f"{where} start: {spec.joint_names[k]} angle {S[j, k]:g} degrees is outside its "
                         f"range [{lo[k]:g}, {hi[k]:g}]")
    if too_far[j]:
        raise ValueError(f"{where}: goal {goal.tolist()} is {r[j]:.4g} from the base, beyond the arm's "
                         f"reach {reach:g}")
    if unreachable[j]:
        raise ValueError(f"{where}: goal {goal.tolist()} is unreachable within the joint ranges: the hand "
                         f"gets no closer than {dist[j]:.4g} (success radius {success_radius:g})")
    raise ValueError(f"{where}: the start posture's hand is already within {success_radius:g} "
                     f"of the goal (distance {gap[j]:.4g})")


def save_tests(tests: Iterable[ReachTest], path: str | os.PathLike) -> None:
    """Writes tests in the format ``load_tests`` reads (atomically: no half-written file)."""
    from xcsf._files import atomic_write

    text = (json.dumps([t.to_json() for t in tests], indent=1) + "\n").encode()
    atomic_write(path, lambda fh: fh.write(text))


def random_tests(n: int, test_border: float, rng: np.random.Generator,
                 success_radius: float | None = None, arm: ArmLike = None) -> list[ReachTest]:
    """n random tests: starts uniform inside the ranges shrunk by ``test_border``; goals the (MuJoCo)
    hand positions of other uniform postures inside the border, so always reachable. Pairs whose start
    hand is already within ``success_radius`` (default: the arm's) of the goal are drawn again."""
    if not isinstance(rng, np.random.Generator):
        raise TypeError(f"rng must be a numpy Generator, got {type(rng).__name__}")
    physics = arm_physics(arm)
    radius = success_radius_or_default(success_radius, physics)
    lo, hi = shrink_ranges(test_border, control_ranges(physics)).T
    tests = []
    while len(tests) < n:
        m = n - len(tests)
        starts = rng.uniform(lo, hi, size=(m, len(lo)))
        goal_postures = rng.uniform(lo, hi, size=(m, len(lo)))
        goals = hand_positions(goal_postures, physics)
        gaps = np.linalg.norm(hand_positions(starts, physics) - goals, axis=1)
        for s, g, gp in zip(starts[gaps > radius], goals[gaps > radius], goal_postures[gaps > radius]):
            tests.append(ReachTest(s, g, len(tests), gp))
    return tests
