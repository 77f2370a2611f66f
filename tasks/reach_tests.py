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
import re
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Iterable, Iterator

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
    "TestList",
    "check_tests",
    "MAX_TEST_CHARS",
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


def load_tests(path: str | os.PathLike, success_radius: float | None = None, arm: ArmLike = None) -> "TestList":
    """Tests from a JSON list of {"start": [n joint angles, degrees], "goal": [d coordinates]} (an
    optional "goal_posture": [n angles] too) for the arm (None: the paper's, n = 3 and goals [x, y]),
    as a ``TestList`` (a sequence of ``ReachTest``).

    Refused with ValueError naming the file, the test index and the problem: not a regular file
    (FileNotFoundError where there is none), not JSON, not a non-empty list of such objects (other
    keys are refused too, to catch typos), a test of more than ``MAX_TEST_CHARS`` characters or
    nested deeper than a test is, lists of the wrong length for the arm, non-numbers, numbers too
    large for a float, NaN/infinity, a start outside the joint ranges, a goal beyond the arm's reach
    or unreachable within the joint ranges (``reachability``), or a start whose hand is already
    within ``success_radius`` (default: the arm's) of the goal (nothing to do; path efficiency
    undefined).

    The file is read in pieces and test by test (``_json_list``), never as one document in memory;
    the tests are kept as arrays (``TestList``: 8 numbers a test for the paper's arm), so memory
    grows by about 70 bytes a test, whatever the file's size or layout.

    Parameters
    ----------
    path : str | os.PathLike
        A JSON file of tests.
    success_radius : float, optional
        The radius a start's hand must lie beyond; None: the arm's.
    arm : ArmLike, optional
        An MJCF path, an ``ArmSpec`` or an ``ArmPhysics``; None: the paper's arm.

    Returns
    -------
    TestList
        The tests, in the file's order.

    Raises
    ------
    FileNotFoundError
        There is no file at ``path``, or no MJCF file at ``arm``.
    ValueError
        Naming the file, test and problem: any of those above (``ArmFileError``: an arm file that
        cannot be read).
    OSError
        The file cannot be read.
    TypeError
        An ``arm`` of another type.
    """
    path = Path(path)
    _check_regular_file(path)
    physics = arm_physics(arm)
    spec = physics.spec
    radius = success_radius_or_default(success_radius, physics)
    # the checks of each test, in the order of the tests, in blocks of LOAD_BLOCK tests at once
    # (vectorised: 100,000 tests in seconds); the first test that fails any check is named
    n, dims = spec.n_joints, spec.hand_dims
    block = _Block(n, dims)
    parts: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = []
    entries = _json_list(path)
    while True:
        try:
            item = next(entries, None)
        except ValueError:  # the file breaks off at this test: the tests before it are checked first
            block.check(path, radius, arm, physics)
            raise
        if item is None:
            break
        i, entry = item
        message = _entry_error(entry, spec)
        if message is not None:
            block.check(path, radius, arm, physics)
            raise ValueError(f"{path}: test {i}: {message}")
        block.add(entry)
        if block.rows == LOAD_BLOCK:
            parts.append(block.check(path, radius, arm, physics))
            block = _Block(n, dims, i + 1)
    if block.rows:
        parts.append(block.check(path, radius, arm, physics))
    starts, goals, goal_postures = (np.concatenate(a) for a in zip(*parts))
    ranges = control_ranges(physics)
    return TestList(np.clip(starts, ranges[:, 0], ranges[:, 1]), goals, goal_postures)


class TestList(Sequence):
    """Reaching tests held as arrays, each a ``ReachTest`` when it is taken (what ``load_tests``
    returns): starts (N, n), goals (N, d), goal postures (N, n), a row of NaN where a test has none.
    Indexing gives a ``ReachTest`` whose ``index`` is its position in the list, a slice a list of
    them."""

    __test__ = False  # not a pytest class

    def __init__(self, starts: ArrayLike, goals: ArrayLike, goal_postures: ArrayLike | None = None):
        self.starts = np.asarray(starts, dtype=float)
        self.goals = np.asarray(goals, dtype=float)
        self.goal_postures = (np.full(self.starts.shape, np.nan) if goal_postures is None
                              else np.asarray(goal_postures, dtype=float))
        if (self.starts.ndim != 2 or self.goals.shape[:1] != self.starts.shape[:1]
                or self.goal_postures.shape != self.starts.shape):
            raise ValueError(f"starts (N, n), goals (N, d) and goal postures (N, n) must have one row per test, got "
                             f"{self.starts.shape}, {self.goals.shape}, {self.goal_postures.shape}")
        for a in (self.starts, self.goals, self.goal_postures):
            a.setflags(write=False)

    def __len__(self) -> int:
        return len(self.starts)

    def __getitem__(self, i):
        if isinstance(i, slice):
            return [self[k] for k in range(*i.indices(len(self)))]
        k = range(len(self))[i]  # IndexError (and negative indices) as a list's
        gp = self.goal_postures[k]
        return ReachTest(self.starts[k], self.goals[k], k, None if np.isnan(gp[0]) else gp)

    def __iter__(self):
        return (self[k] for k in range(len(self)))


def check_tests(tests: Sequence[ReachTest], spec: ArmSpec) -> None:
    """``check_test`` of every test (of a ``TestList`` at once: its arrays' widths).

    Parameters
    ----------
    tests : Sequence[ReachTest]
        The tests (a ``TestList`` too).
    spec : ArmSpec
        The arm.

    Raises
    ------
    ValueError
        As ``check_test``, for the first test that fails.
    """
    if isinstance(tests, TestList):
        if len(tests) and (tests.starts.shape[1] != spec.n_joints or tests.goals.shape[1] != spec.hand_dims):
            check_test(tests[0], spec)
        return
    for t in tests:
        check_test(t, spec)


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


#: Tests checked at once by ``load_tests``.
LOAD_BLOCK = 4096
#: The longest test a tests file may hold, in characters of JSON (a test of the 32 joints an arm
#: may have is under 2,000): a longer one is refused before it is read on.
MAX_TEST_CHARS = 1 << 16
#: Characters ``load_tests`` reads from a file at a time.
READ_CHARS = 1 << 20
#: Digits of a JSON integer beyond which it is no float (1e300 has 301).
_MAX_INT_DIGITS = 300


class _Block:
    """Up to ``LOAD_BLOCK`` tests of a file as arrays, the first one test ``first`` of the file."""

    def __init__(self, n: int, dims: int, first: int = 0):
        self.first, self.rows = first, 0
        self.starts, self.goals = np.empty((LOAD_BLOCK, n)), np.empty((LOAD_BLOCK, dims))
        self.goal_postures = np.full((LOAD_BLOCK, n), np.nan)

    def add(self, entry: dict) -> None:
        self.starts[self.rows], self.goals[self.rows] = entry["start"], entry["goal"]
        if "goal_posture" in entry:
            self.goal_postures[self.rows] = entry["goal_posture"]
        self.rows += 1

    def check(self, path, radius, arm, physics) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``_check_block`` of the rows so far; the rows."""
        rows = slice(0, self.rows)
        _check_block(path, self.starts[rows], self.goals[rows], self.first, radius, arm, physics)
        return self.starts[rows], self.goals[rows], self.goal_postures[rows]


def _check_regular_file(path: Path) -> None:
    """FileNotFoundError where there is no file at ``path``, ValueError naming what it is where it is
    not a regular file (a folder, a device such as /dev/zero, a pipe)."""
    import stat

    from xcsf._files import file_kind

    try:
        mode = os.stat(path).st_mode
    except FileNotFoundError:
        raise FileNotFoundError(f"tests file not found: {path}") from None
    except OSError as e:
        raise OSError(f"cannot read tests file {path}: {e.strerror or e}") from None
    if not stat.S_ISREG(mode):
        raise ValueError(f"tests file {path} is {file_kind(mode)}, not a regular file: give a JSON file of tests")


class _Huge(str):
    """A JSON number too large for a float, as written (``load_tests`` names it)."""


def _parse_int(text: str):
    return int(text) if len(text.lstrip("-")) <= _MAX_INT_DIGITS else _Huge(text)


def _parse_float(text: str):
    v = float(text)
    return v if math.isfinite(v) else _Huge(text)


def _short(value, limit: int = 80) -> str:
    text = repr(value)
    return text if len(text) <= limit else f"{text[:limit]}... ({len(text)} characters)"


_WHITESPACE = re.compile(r"[ \t\n\r]*")


def _json_list(path: Path) -> Iterator[tuple[int, object]]:
    """(index, value) of each element of the JSON list in ``path``, read ``READ_CHARS`` at a time and
    decoded one element at a time (``json``'s own decoder: duplicate keys refused, numbers too
    large for a float kept as ``_Huge``), so that only one element is ever held as Python objects.
    ValueError naming the file for what is not such a list: not UTF-8, not JSON (where, as ``json``
    says it), another value than a list, an empty list, an element longer than ``MAX_TEST_CHARS`` or
    nested too deeply for the decoder."""
    decoder = json.JSONDecoder(object_pairs_hook=unique_keys_hook(path), parse_int=_parse_int,
                               parse_float=_parse_float)
    with open(path, encoding="utf-8") as fh:
        reader = _Reader(fh, path)
        try:
            first = reader.next_char()
            if first != "[":
                value = reader.value(decoder, "the file")
                raise ValueError(f"{path}: expected a non-empty JSON list of tests, got {type(value).__name__}")
            reader.pos += 1
            if reader.next_char() == "]":
                raise ValueError(f"{path}: expected a non-empty JSON list of tests, got list (empty)")
            i = 0
            while True:
                yield i, reader.value(decoder, f"test {i}")
                c = reader.next_char()
                reader.pos += 1
                if c == "]":
                    break
                if c != ",":
                    reader.refuse(f"Expecting ',' delimiter or ']' after test {i}", reader.pos - 1)
                i += 1
            if reader.next_char():
                reader.refuse("Extra data after the list of tests", reader.pos)
        except UnicodeDecodeError as e:
            raise ValueError(f"{path}: not valid JSON: not UTF-8 text ({e.reason} at byte {e.start} of a piece)") \
                from None


class _Reader:
    """A text file read in pieces, a position in the piece kept, and where the piece lies in the file."""

    def __init__(self, fh, path):
        self.fh, self.path = fh, path
        self.buf, self.pos, self.eof = "", 0, False
        self.chars, self.lines = 0, 0  # of the file before ``buf``

    def more(self) -> bool:
        """Reads the next piece (dropping what is consumed); False at the end of the file."""
        if self.eof:
            return False
        piece = self.fh.read(READ_CHARS)
        if not piece:
            self.eof = True
            return False
        done = self.buf[:self.pos]
        self.chars, self.lines = self.chars + len(done), self.lines + done.count("\n")
        self.buf, self.pos = self.buf[self.pos:] + piece, 0
        return True

    def next_char(self) -> str:
        """The next character that is not whitespace ('' at the end of the file), not consumed."""
        while True:
            self.pos = _WHITESPACE.match(self.buf, self.pos).end()
            if self.pos < len(self.buf):
                return self.buf[self.pos]
            if not self.more():
                return ""

    def value(self, decoder: json.JSONDecoder, what: str):
        """The JSON value at the position, after whitespace (consumed), reading on while it may go on."""
        self.next_char()
        while True:
            end = None
            try:
                value, end = decoder.raw_decode(self.buf, self.pos)
            except json.JSONDecodeError as e:
                if self.eof:
                    self.refuse(e.msg, e.pos)
            except RecursionError:
                raise ValueError(f"{self.path}: {what} is nested too deeply (a test is an object of lists of "
                                 "numbers)") from None
            if (len(self.buf) if end is None else end) - self.pos > MAX_TEST_CHARS:
                raise ValueError(f"{self.path}: {what} is longer than {MAX_TEST_CHARS} characters of JSON (a test is "
                                 "an object of lists of numbers, a few hundred characters)")
            if end is not None and (self.eof or not _may_go_on(value, self.buf, end)):
                self.pos = end
                return value
            self.more()

    def refuse(self, message: str, pos: int):
        """ValueError: not valid JSON, where (as ``json`` says it: line, column, character)."""
        line = self.lines + self.buf.count("\n", 0, pos) + 1
        column = pos - self.buf.rfind("\n", 0, pos)
        raise ValueError(f"{self.path}: not valid JSON: {message}: line {line} column {column} (char "
                         f"{self.chars + pos})")


_NUMBER_TAIL = frozenset("0123456789.eE+-")


def _may_go_on(value, buf: str, end: int) -> bool:
    """Whether the value json read may be the start of a longer one the next piece completes: one
    that ends the piece, or a number followed only by what could continue it (a piece ending on
    ``12.`` or ``12e-``, which json reads as 12)."""
    if end == len(buf):
        return True
    return isinstance(value, (int, float)) and not isinstance(value, bool) and set(buf[end:]) <= _NUMBER_TAIL


def _entry_error(entry, spec: ArmSpec) -> str | None:
    """What is wrong with one test's JSON structure for the arm, or None."""
    if (not isinstance(entry, dict) or "start" not in entry or "goal" not in entry
            or not set(entry) <= {"start", "goal", "goal_posture"}):
        keys = sorted(entry) if isinstance(entry, dict) else type(entry).__name__
        return (f"expected an object with keys 'start' and 'goal' (and optionally 'goal_posture'), got "
                f"{_short(keys)}")
    joints = f"{spec.n_joints} joint angles in degrees ({', '.join(spec.joint_names)})"
    for key, size, what in (("start", spec.n_joints, joints), ("goal", spec.hand_dims,
                                                                f"{spec.hand_dims} hand coordinates"),
                            ("goal_posture", spec.n_joints, joints)):
        if key not in entry:
            continue
        v = entry[key]
        huge = [x for x in v if isinstance(x, _Huge)] if type(v) is list else []
        if huge:
            text = str(huge[0])
            shown = text if len(text) <= 24 else f"{text[:20]}... ({len(text)} characters)"
            return f"'{key}' holds a number too large for a float: {shown}"
        if type(v) is not list or not all(type(x) in (int, float) for x in v):
            return f"'{key}' must be a list of {what}, got {_short(v)}"
        if len(v) != size:
            return f"'{key}' must be a list of {what} for the arm {spec.path.name}, got {len(v)} numbers"
        if not all(math.isfinite(x) for x in v):
            return f"'{key}' contains NaN or infinity: {_short(v)}"
    return None


def _check_block(path, starts, goals, first: int, success_radius: float, arm, physics) -> None:
    """The numeric checks of the tests ``starts``, ``goals`` (rows), the first being test ``first``
    of the file (start in range, goal in reach and reachable, start not already at the goal);
    ValueError naming the first test that fails one."""
    if not len(starts):
        return
    S, G = starts, goals
    ranges = control_ranges(physics)
    lo, hi = ranges[:, 0], ranges[:, 1]
    spec = physics.spec
    slack = RANGE_SLACK_DEG
    out_of_range = (S < lo - slack) | (S > hi + slack)
    r = _norms(G - spec.anchors[0, :spec.hand_dims])  # from the first joint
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
    where, goal = f"{path}: test {first + j}", G[j]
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


def _norms(D: np.ndarray) -> np.ndarray:
    """Row norms of ``D``; rows whose squares overflow (a goal of 1e308) are scaled first, so that
    they too get their finite norm (and no overflow warning)."""
    with np.errstate(over="ignore"):
        r = np.linalg.norm(D, axis=1)
    big = np.isinf(r)
    if big.any():
        scale = np.max(np.abs(D[big]), axis=1)
        r[big] = scale * np.linalg.norm(D[big] / scale[:, None], axis=1)
    return r


def save_tests(tests: Iterable[ReachTest], path: str | os.PathLike) -> None:
    """Writes tests in the format ``load_tests`` reads (atomically: no half-written file).

    Parameters
    ----------
    tests : Iterable[ReachTest]
        The tests, in order.
    path : str | os.PathLike
        The file (replaced atomically if it exists).

    Raises
    ------
    ValueError
        ``path`` is not a regular file (a device, a pipe).
    OSError
        The file cannot be written: FileNotFoundError for a missing folder, IsADirectoryError for
        a folder, ``WriteError`` (the old file kept) for a failed write.
    """
    from xcsf._files import atomic_write

    text = (json.dumps([t.to_json() for t in tests], indent=1) + "\n").encode()
    atomic_write(path, lambda fh: fh.write(text))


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
