"""The tests JSON format (docs/file-formats.md): a tests file read in flat memory whatever its
size (in pieces, test by test, by json's own decoder), checked in vectorised blocks, kept as arrays
(``TestList``), and written atomically (``save_tests``). What a test is and each arm's suites:
``tasks.reach_tests``; ``tasks.reaching`` re-exports both, as the suite's domains do.
"""

from __future__ import annotations

import json
import math
import os
import re
import stat
from collections.abc import Sequence
from pathlib import Path
from typing import Iterable, Iterator

import numpy as np
from numpy.typing import ArrayLike

from tasks.arm_spec import ArmSpec
from tasks.physics import ArmLike, arm_physics, control_ranges, hand_positions
from tasks.postures import RANGE_SLACK_DEG
from tasks.reach_tests import ReachTest, check_test, closest_distances, success_radius_or_default
from xcsf._files import unique_keys_hook

__all__ = ["load_tests", "TestList", "check_tests", "save_tests", "MAX_TEST_CHARS", "LOAD_BLOCK", "READ_CHARS"]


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
