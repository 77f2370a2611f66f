"""Each arm's standard suite of reaching tests: the paper's 78 for the paper's arm
(``tasks.reach_tests.level_tests``); for any other arm 100 random tests drawn with seed
``SUITE_SEED`` (``random_tests``), read from the file committed beside the arm's MJCF where one
exists (``suite_file``; ``write_suite`` made the shipped 3-D arms' at test border 0.3, and a test
checks each is what the generator gives).
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from tasks import paper_arm
from tasks.physics import ArmLike, arm_physics
from tasks.reach_tests import DEFAULT_TEST_BORDER, ReachTest, level_tests, random_tests
from tasks.tests_file import load_tests, save_tests

__all__ = ["SUITE_SEED", "SUITE_SIZE", "suite_tests", "suite_file", "write_suite"]

#: The seed and size of the random tests of an arm's standard suite (``suite_tests``).
SUITE_SEED = 0
SUITE_SIZE = 100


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

    Parameters
    ----------
    test_border : float, default 0.3
        Fraction of each joint range left out at both ends, in [0, 0.5).
    arm : ArmLike, optional
        An MJCF path, an ``ArmSpec`` or an ``ArmPhysics``; None: the paper's arm.

    Returns
    -------
    list of ReachTest

    Raises
    ------
    ValueError
        ``test_border`` outside [0, 0.5), or a committed suite file that does not load.
    TypeError
        An ``arm`` of another type.
    FileNotFoundError
        No MJCF file at ``arm``.
    ArmFileError
        An MJCF file whose arm cannot be read (a ValueError).
    """
    physics = arm_physics(arm)
    spec = physics.spec
    if not paper_arm.is_paper_arm(spec):
        committed = suite_file(spec.path)
        defaults = spec.chosen_hand is None and spec.chosen_joints is None and not spec.joint_ranges
        if test_border == DEFAULT_TEST_BORDER and committed.is_file() and defaults:
            return list(load_tests(committed, arm=physics))
        return random_tests(SUITE_SIZE, test_border, np.random.default_rng(SUITE_SEED), arm=physics)
    return level_tests(test_border, physics)


def suite_file(arm_path: str | os.PathLike) -> Path:
    """Where an arm's committed suite lives: ``<arm file without .xml>.tests.json`` beside it.

    Parameters
    ----------
    arm_path : str | os.PathLike
        The arm's MJCF file.

    Returns
    -------
    pathlib.Path
        The suite's file (which may not exist).
    """
    arm_path = Path(arm_path)
    return arm_path.with_name(arm_path.stem + ".tests.json")


def write_suite(arm_path: str | os.PathLike, path: str | os.PathLike | None = None) -> Path:
    """Writes an arm's standard suite at test border 0.3 (``suite_tests``' generator) to ``path``
    (default: ``suite_file``); returns the path. How the shipped suites were made.

    Parameters
    ----------
    arm_path : str | os.PathLike
        The arm's MJCF file.
    path : str | os.PathLike, optional
        Where to write; None: ``suite_file(arm_path)``.

    Returns
    -------
    pathlib.Path
        The file written.

    Raises
    ------
    FileNotFoundError
        No MJCF file at ``arm_path``.
    ArmFileError
        An MJCF file whose arm cannot be read (a ValueError).
    OSError
        The file cannot be written (as ``save_tests``).
    """
    physics = arm_physics(arm_path)
    tests = random_tests(SUITE_SIZE, DEFAULT_TEST_BORDER, np.random.default_rng(SUITE_SEED), arm=physics)
    path = suite_file(arm_path) if path is None else Path(path)
    save_tests(tests, path)
    return path
