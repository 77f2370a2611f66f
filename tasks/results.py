"""The reaching results: one record per test, a suite's summary, its text table and its JSON file.

A record (``make_record``) keeps per test the index, start posture, goal, success, outcome, steps,
path efficiency (``tasks.metrics.path_efficiency``: straight line from the hand's start to the first
point within the radius, over the path the hand travelled up to there; None unless reached), final
and smallest distance, and the whole trajectory: joint angles in degrees rounded to 1e-6 and hand
positions rounded to 1e-8 arm units (metrics are computed before rounding). ``save_results`` writes
{"format", "version", "meta", "summary", "tests": records} atomically; ``load_results`` reads it.

A run of many tests is written as it runs, in flat memory: ``ResultsWriter`` takes one record at a
time (``add``: its JSON goes to a spool file beside the target at once, the record is dropped) and
``finish(summary)`` writes the file, summary first as always, atomically (a temporary beside the
target, renamed over it); ``SuiteSummary`` keeps of each record only what the summary needs. The
file is byte for byte the one ``json.dumps`` of the whole document gives.
"""

from __future__ import annotations

import array
import io
import json
import os
import shutil
import sys
import tempfile
from pathlib import Path
from typing import Sequence

import numpy as np

from tasks import metrics
from tasks.episodes import OUTCOMES
from tasks.reach_tests import ReachTest
from xcsf._files import STDOUT, atomic_write, jsonable, noted, temporary_beside, write_failed, write_target

__all__ = ["RESULTS_FORMAT", "RESULTS_VERSION", "make_record", "summarise_records", "SuiteSummary", "format_table",
           "ResultsWriter", "save_results", "load_results"]

RESULTS_FORMAT = "xcsf-arm-reach-results"
RESULTS_VERSION = 1

_POSTURE_DECIMALS = 6
_HAND_DECIMALS = 8


def make_record(test: ReachTest, outcome: str, steps: int, final_distance: float, min_distance: float,
                postures: np.ndarray, hand_path: np.ndarray, radius: float) -> dict:
    """The record of one finished test (see the module docstring).

    Parameters
    ----------
    test : ReachTest
        The test.
    outcome : str
        One of ``tasks.reaching.OUTCOMES``.
    steps : int
        Steps taken.
    final_distance : float
        The hand's distance to the goal at the end.
    min_distance : float
        Its smallest distance during the episode.
    postures : numpy.ndarray
        The joint trajectory (steps + 1, n), degrees.
    hand_path : numpy.ndarray
        The hand trajectory (steps + 1, d).
    radius : float
        The success radius (for the path efficiency).

    Returns
    -------
    dict
        The record, of JSON values.
    """
    goal = np.asarray(test.goal, dtype=float)
    success = outcome == "reached"
    eff = metrics.path_efficiency(hand_path, goal, radius) if success else None
    return {
        "index": int(test.index),
        "start": np.asarray(test.start, dtype=float).tolist(),
        "goal": goal.tolist(),
        "success": success,
        "outcome": outcome,
        "steps": int(steps),
        "path_efficiency": eff,
        "final_distance": float(final_distance),
        "min_distance": float(min_distance),
        "postures": np.round(postures, _POSTURE_DECIMALS).tolist(),
        "hand_path": np.round(hand_path, _HAND_DECIMALS).tolist(),
    }


class SuiteSummary:
    """A suite run's summary of records given one at a time (``add``): ``tasks.metrics.Summary``, the
    count of each outcome, and a planning controller's cost per test (the ``controller`` entry's
    ``planning_s`` and ``detour``); ``summary`` is ``summarise_records`` of the same records."""

    def __init__(self):
        self.metrics = metrics.Summary()
        self.outcomes = dict.fromkeys(OUTCOMES, 0)
        self._planning = array.array("d")
        self.detours = 0

    def add(self, record: dict) -> None:
        self.metrics.add(record)
        if record["outcome"] in self.outcomes:
            self.outcomes[record["outcome"]] += 1
        info = record.get("controller", {})
        if "planning_s" in info:
            self._planning.append(info["planning_s"])
            self.detours += bool(info.get("detour"))

    def summary(self, method: str | None = None, wall_time_s: float | None = None) -> dict:
        s = self.metrics.result()
        s["outcomes"] = dict(self.outcomes)
        if method is not None:
            s = {"method": method, **s}
        if wall_time_s is not None:
            s["wall_time_s"] = float(wall_time_s)
        return s

    def planning(self) -> dict:
        """What a planning controller cost over the run (``{}`` for other controllers): the planning
        seconds per test (mean, max) and the number of tests that took a planned detour."""
        if not self._planning:
            return {}
        return {"planning_s": {"mean": float(np.mean(self._planning)), "max": float(np.max(self._planning))},
                "detours": self.detours}


def summarise_records(records: Sequence[dict], method: str | None = None, wall_time_s: float | None = None) -> dict:
    """``tasks.metrics.summarise`` plus the count of each outcome (and method, wall time if given).

    Parameters
    ----------
    records : Sequence[dict]
        Records of ``make_record``.
    method : str, optional
        The method's name, the summary's first entry.
    wall_time_s : float, optional
        The run's wall time.

    Returns
    -------
    dict
        The summary (``run_suite``'s).
    """
    s = SuiteSummary()
    for r in records:
        s.add(r)
    return s.summary(method, wall_time_s)


def _fmt(x, spec=".4f"):
    return "-" if x is None else format(x, spec)


def format_table(summaries: Sequence[dict], records: Sequence[dict] | None = None,
                 title: str | None = None) -> str:
    """Text table: with ``records``, one row per test first; then one summary row per method.

    Parameters
    ----------
    summaries : Sequence[dict]
        One summary per method (``summarise_records``).
    records : Sequence[dict], optional
        Records of one row each.
    title : str, optional
        The table's first line.

    Returns
    -------
    str
        The table, without a final newline.
    """
    lines = []
    if title:
        lines.append(title)
    if records:
        lines.append(f"{'test':>4}  {'start (deg)':>26}  {'goal':>17}  {'outcome':>8}  {'steps':>5}  "
                     f"{'path eff':>8}  {'final d':>7}")
        for r in records:
            start = "[" + ", ".join(f"{v:7.2f}" for v in r["start"]) + "]"
            goal = "[" + ", ".join(f"{v:7.3f}" for v in r["goal"]) + "]"
            lines.append(f"{r['index']:>4}  {start:>26}  {goal:>17}  {r['outcome']:>8}  {r['steps']:>5}  "
                         f"{_fmt(r['path_efficiency']):>8}  {r['final_distance']:7.4f}")
        lines.append("")
    lines.append(f"{'method':<10} {'success':>13} {'path eff':>9} {'mean steps':>10} {'time s':>7}  outcomes")
    for s in summaries:
        rate = f"{s['n_success']}/{s['n_tests']} {100 * s['success_rate']:5.1f}%"
        outs = " ".join(f"{k}={v}" for k, v in s.get("outcomes", {}).items() if v)
        wall = s.get("wall_time_s")
        lines.append(f"{s.get('method', '?'):<10} {rate:>13} {_fmt(s['mean_path_efficiency']):>9} "
                     f"{s['mean_steps']:>10.1f} {_fmt(wall, '.1f'):>7}  {outs}")
    return "\n".join(lines)


def _dumps(value) -> str:
    return json.dumps(jsonable(value), allow_nan=False)


def _record_json(record: dict) -> str:
    """``_dumps(record)``, three times faster for a record of plain values (what ``make_record``
    makes: ``json`` writes them as ``jsonable`` would; anything else goes through ``jsonable``)."""
    try:
        return json.dumps(record, allow_nan=False)
    except (TypeError, ValueError):
        return _dumps(record)


class ResultsWriter:
    """Writes a results file (``save_results``' format) as the records come, in flat memory (module
    docstring). ``add(record)`` for each test in order, then ``finish(summary)``; until then the
    target is untouched, and ``abort()`` (or leaving a ``with`` block by an exception) removes the
    spool and leaves the old file as it was. ``path`` ``-``: standard output, at ``finish``.

    The spool is named like the project's temporaries (``.<name>.<pid>.<random>.tmp.spool`` beside
    the target), so the next write to the target removes one that a killed run left."""

    def __init__(self, path: str | os.PathLike, meta: dict | None = None):
        self.path = path
        self._prefix = (f'{{"format": {_dumps(RESULTS_FORMAT)}, "version": {_dumps(RESULTS_VERSION)}, '
                        f'"meta": {_dumps(meta or {})}, "summary": ')
        if os.fspath(path) == STDOUT:
            self._spool, self._spool_path = tempfile.TemporaryFile("w+b"), None
        else:
            target = write_target(path, "results")
            fd, self._spool_path = temporary_beside(target, ".tmp.spool")
            self._spool = os.fdopen(fd, "w+b")
        self.n_records = 0

    def add(self, record: dict) -> None:
        """Spools one test's record (its JSON, at once)."""
        try:
            self._spool.write(((", " if self.n_records else "") + _record_json(record)).encode())
        except OSError as e:
            self.abort()
            existed = os.fspath(self.path) != STDOUT and os.path.exists(self.path)
            raise noted(write_failed(e, self.path, existed), f"the run stopped at test record {self.n_records}") \
                from None
        self.n_records += 1

    def finish(self, summary: dict) -> None:
        """Writes the file: the format, meta, ``summary`` and every record added, in one atomic rename."""
        head = (self._prefix + _dumps(summary) + ', "tests": [').encode()

        def write(fh):
            fh.write(head)
            self._spool.flush()
            self._spool.seek(0)
            shutil.copyfileobj(self._spool, fh, 1 << 20)
            fh.write(b"]}\n")
        try:
            if self._spool_path is None:
                out = sys.stdout.buffer if hasattr(sys.stdout, "buffer") else None
                if out is None:  # a text stream (a test's capture): the document as text
                    buf = io.BytesIO()
                    write(buf)
                    sys.stdout.write(buf.getvalue().decode())
                else:
                    sys.stdout.flush()
                    write(out)
                    out.flush()
            else:
                atomic_write(self.path, write)
        finally:
            self.abort()

    def abort(self) -> None:
        """Drops the spool; the target stays as it was. Never raises: closing a spool on a full disk
        fails to flush what is dropped anyway, and must not hide the error that says so."""
        try:
            self._spool.close()
        except OSError:
            pass
        if self._spool_path is not None and os.path.exists(self._spool_path):
            os.unlink(self._spool_path)

    def __enter__(self) -> "ResultsWriter":
        return self

    def __exit__(self, kind, value, tb) -> None:
        self.abort()


def save_results(path: str | os.PathLike, summary: dict, records: Sequence[dict], meta: dict | None = None) -> None:
    """Writes one suite run as JSON: {"format", "version", "meta", "summary", "tests": records}
    (``ResultsWriter``, the one writer of the format).

    Parameters
    ----------
    path : str | os.PathLike
        The file (replaced atomically if it exists); ``-``: standard output.
    summary : dict
        The run's summary.
    records : Sequence[dict]
        Its records.
    meta : dict, optional
        What the run was (JSON values).

    Raises
    ------
    ValueError
        ``path`` is not a regular file (a device, a pipe).
    OSError
        The file cannot be written: FileNotFoundError for a missing folder, IsADirectoryError for
        a folder, ``WriteError`` (the old file kept) for a failed write.
    """
    with ResultsWriter(path, meta) as writer:
        for r in records:
            writer.add(r)
        writer.finish(summary)


def load_results(path: str | os.PathLike) -> dict:
    """Reads a file written by ``save_results`` (ValueError if it is not one).

    Parameters
    ----------
    path : str | os.PathLike
        A results file.

    Returns
    -------
    dict
        The document: ``format``, ``version``, ``meta``, ``summary`` and ``tests``.

    Raises
    ------
    ValueError
        The file cannot be read, is not JSON, or is not a results file.
    """
    path = Path(path)
    try:
        data = json.loads(path.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as e:
        raise ValueError(f"{path}: not a readable results file: {e}") from None
    if not isinstance(data, dict) or data.get("format") != RESULTS_FORMAT:
        raise ValueError(f"{path}: not an xcsf-arm results file")
    return data
