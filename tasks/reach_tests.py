"""The reaching tests (SPEC section 3) of any arm: what a test is, the paper's level tests and random
ones, and the success radius that goes with an arm.

Any arm of the testbed's convention (``tasks.arm_spec``): every function takes ``arm`` (None: the
paper's planar arm; an MJCF path; or an ``ArmPhysics``). A posture has the arm's n joint angles
(degrees), a goal its d hand coordinates (2 in the plane, 3 in space).

- ``ReachTest``: one start posture and one goal (and the goal's posture where known).
- ``level_tests(test_border, arm)``: the paper's suite built on any arm (its 78 tests on the paper's);
  ``random_tests(n, test_border, rng, arm=...)``: random reachable ones.
- Elsewhere: each arm's standard suite (``suite_tests``) is ``tasks.suites``; the tests JSON format
  (``load_tests``, ``save_tests``, ``TestList``) is ``tasks.tests_file``.
- ``success_radius(arm)``: 0.05 for the paper's arm, scaled by reach for others.

``tasks.reaching`` (the dm_control task) re-exports these names and theirs, as the suite's domains do.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike

from tasks import reachability
from tasks.arm_spec import ArmSpec
from tasks.physics import ArmLike, arm_physics, control_ranges, hand_positions
from tasks.postures import finite_vector, shrink_ranges

__all__ = [
    "SUCCESS_RADIUS",
    "DEFAULT_TEST_BORDER",
    "success_radius",
    "success_radius_or_default",
    "ReachTest",
    "check_test",
    "level_tests",
    "closest_distances",
    "random_tests",
]

#: The hand has reached the goal within this distance (paper section 4).
SUCCESS_RADIUS = 0.05
#: The paper's trajectories (Figure 7) use test border 0.3.
DEFAULT_TEST_BORDER = 0.3


def success_radius(arm: ArmLike = None) -> float:
    """The default success radius of an arm: ``SUCCESS_RADIUS`` (0.05) for the paper's arm, scaled
    by reach for others (``ArmSpec.scaled``: 0.0092 m for the shipped 3-D arms, reach 0.66 m).

    Parameters
    ----------
    arm : ArmLike, optional
        An MJCF path, an ``ArmSpec`` or an ``ArmPhysics``; None: the paper's arm.

    Returns
    -------
    float
        The radius, in the arm's hand units.

    Raises
    ------
    TypeError
        An ``arm`` of another type.
    FileNotFoundError
        No MJCF file at ``arm``.
    ArmFileError
        An MJCF file whose arm cannot be read (a ValueError).
    """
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
    """ValueError unless the test's start has the arm's joints and its goal the arm's hand space.

    Parameters
    ----------
    test : ReachTest
        The test.
    spec : ArmSpec
        The arm.

    Raises
    ------
    ValueError
        A start of another number of joints, or a goal of another number of coordinates.
    """
    if test.start.shape[0] != spec.n_joints:
        raise ValueError(f"test {test.index}: start has {test.start.shape[0]} joint angles, but the arm is "
                         f"{spec.describe()}")
    if test.goal.shape[0] != spec.hand_dims:
        raise ValueError(f"test {test.index}: goal has {test.goal.shape[0]} coordinates, but the arm is "
                         f"{spec.describe()} (goals [x, y{', z' if spec.hand_dims == 3 else ''}])")


def level_tests(test_border: float = DEFAULT_TEST_BORDER, arm: ArmLike = None) -> list[ReachTest]:
    """The paper's suite built on any arm (the paper's arm: its 78 tests, ``suite_tests``): starts
    with each joint at the low end, centre or high end of its range shrunk by the border (3^n);
    goals the arm's own hand at the all-low, all-centre and all-high postures, each from the starts
    other than its own posture; goal-major, starts with the first joint slowest. For the paper's
    arm with a changed body (``tasks.adapt``): the same tests, the goals where that body's hand is.

    Parameters
    ----------
    test_border : float, default 0.3
        Fraction of each joint range left out at both ends, in [0, 0.5).
    arm : ArmLike, optional
        An MJCF path, an ``ArmSpec`` or an ``ArmPhysics``; None: the paper's arm.

    Returns
    -------
    list of ReachTest
        3 * (3^n - 1) tests.

    Raises
    ------
    ValueError
        ``test_border`` outside [0, 0.5).
    TypeError
        An ``arm`` of another type.
    FileNotFoundError
        No MJCF file at ``arm``.
    ArmFileError
        An MJCF file whose arm cannot be read (a ValueError).
    """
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


def closest_distances(goals: ArrayLike, stop_below: float | None = None, arm: ArmLike = None) -> np.ndarray:
    """``reachability.closest_postures``' distances for goals (k, d): how close the arm's hand can come.

    Parameters
    ----------
    goals : ArrayLike
        Goals (k, d) in hand coordinates.
    stop_below : float, optional
        A goal this close stops being refined (its distance is then only known to be below it).
    arm : ArmLike, optional
        An MJCF path, an ``ArmSpec`` or an ``ArmPhysics``; None: the paper's arm.

    Returns
    -------
    numpy.ndarray
        (k,) distances.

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
    return reachability.closest_postures(goals, arm, stop_below=stop_below)[1]


def success_radius_or_default(radius: float | None, arm: ArmLike = None) -> float:
    """``radius`` if given, else the arm's default (``success_radius``).

    Parameters
    ----------
    radius : float | None
        The radius given, or None.
    arm : ArmLike, optional
        The arm whose default applies (``success_radius``); None: the paper's arm.

    Returns
    -------
    float

    Raises
    ------
    TypeError
        With ``radius`` None: an ``arm`` of another type.
    FileNotFoundError
        With ``radius`` None: no MJCF file at ``arm``.
    ArmFileError
        With ``radius`` None: an MJCF file whose arm cannot be read (a ValueError).
    """
    return success_radius(arm) if radius is None else float(radius)


def random_tests(n: int, test_border: float, rng: np.random.Generator,
                 success_radius: float | None = None, arm: ArmLike = None) -> list[ReachTest]:
    """n random tests: starts uniform inside the ranges shrunk by ``test_border``; goals the (MuJoCo)
    hand positions of other uniform postures inside the border, so always reachable. Pairs whose start
    hand is already within ``success_radius`` (default: the arm's) of the goal are drawn again.

    Parameters
    ----------
    n : int
        Number of tests.
    test_border : float
        Fraction of each joint range left out at both ends, in [0, 0.5).
    rng : numpy.random.Generator
        Draws the postures.
    success_radius : float, optional
        The radius a start's hand must lie beyond; None: the arm's.
    arm : ArmLike, optional
        An MJCF path, an ``ArmSpec`` or an ``ArmPhysics``; None: the paper's arm.

    Returns
    -------
    list of ReachTest
        ``n`` tests, with their goal postures.

    Raises
    ------
    TypeError
        ``rng`` is not a numpy Generator, or an ``arm`` of another type.
    ValueError
        ``test_border`` outside [0, 0.5).
    FileNotFoundError
        No MJCF file at ``arm``.
    ArmFileError
        An MJCF file whose arm cannot be read (a ValueError).
    """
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
