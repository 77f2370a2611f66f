"""The reaching results: one record per test, a suite's summary, its text table and its JSON file.

A record (``make_record``) keeps per test the index, start posture, goal, success, outcome, steps,
path efficiency (``tasks.metrics.path_efficiency``: straight line from the hand's start to the first
point within the radius, over the path the hand travelled up to there; None unless reached), final
and smallest distance, and the whole trajectory: joint angles in degrees rounded to 1e-6 and hand
positions rounded to 1e-8 arm units (metrics are computed before rounding). ``save_results`` writes
{"format", "version", "meta", "summary", "tests": records} atomically; ``load_results`` reads it.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Sequence

import numpy as np

from tasks import metrics
from tasks.reaching import OUTCOMES, ReachTest
from xcsf._files import write_json

__all__ = ["RESULTS_FORMAT", "RESULTS_VERSION", "make_record", "summarise_records", "format_table",
           "save_results", "load_results"]

RESULTS_FORMAT = "xcsf-arm-reach-results"
RESULTS_VERSION = 1

_POSTURE_DECIMALS = 6
_HAND_DECIMALS = 8


def make_record(test: ReachTest, outcome: str, steps: int, final_distance: float, min_distance: float,
                postures: np.ndarray, hand_path: np.ndarray, radius: float) -> dict:
    """The record of one finished test (see the module docstring)."""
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


def summarise_records(records: Sequence[dict], method: str | None = None, wall_time_s: float | None = None) -> dict:
    """``tasks.metrics.summarise`` plus the count of each outcome (and method, wall time if given)."""
    s = metrics.summarise(records)
    s["outcomes"] = {o: sum(1 for r in records if r["outcome"] == o) for o in OUTCOMES}
    if records and "time_s" in records[0]:  # the continuous plant's measures in time
        s.update(metrics.summarise_in_time(records))
    if method is not None:
        s = {"method": method, **s}
    if wall_time_s is not None:
        s["wall_time_s"] = float(wall_time_s)
    return s


def _fmt(x, spec=".4f"):
    return "-" if x is None else format(x, spec)


def format_table(summaries: Sequence[dict], records: Sequence[dict] | None = None,
                 title: str | None = None) -> str:
    """Text table: with ``records``, one row per test first; then one summary row per method."""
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


def save_results(path: str | os.PathLike, summary: dict, records: Sequence[dict], meta: dict | None = None) -> None:
    """Writes one suite run as JSON: {"format", "version", "meta", "summary", "tests": records}."""
    write_json(path, {"format": RESULTS_FORMAT, "version": RESULTS_VERSION, "meta": meta or {},
                             "summary": summary, "tests": list(records)})


def load_results(path: str | os.PathLike) -> dict:
    """Reads a file written by ``save_results`` (ValueError if it is not one)."""
    path = Path(path)
    try:
        data = json.loads(path.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as e:
        raise ValueError(f"{path}: not a readable results file: {e}") from None
    if not isinstance(data, dict) or data.get("format") != RESULTS_FORMAT:
        raise ValueError(f"{path}: not an xcsf-arm results file")
    return data
