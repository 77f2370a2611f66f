"""Reaching-test metrics (paper section 4, SPEC section 3): success, path efficiency, summaries.

A test is a recorded hand path (T, d): the hand positions from the start (row 0) after each step,
d = 2 for a planar arm, 3 in space. "Within radius" means a distance to the goal <= ``radius`` (0.05
arm units in the paper).
"""

from __future__ import annotations

import array
import math

import numpy as np

__all__ = ["reached", "path_efficiency", "summarise", "Summary"]


def _path_goal(hand_path, goal, radius):
    path = np.asarray(hand_path, dtype=float)
    g = np.asarray(goal, dtype=float)
    if path.ndim != 2 or path.shape[1] not in (2, 3) or path.shape[0] < 1:
        raise ValueError(f"hand_path must have shape (T, d) with T >= 1 and d = 2 or 3, got {path.shape}")
    if g.shape != (path.shape[1],):
        raise ValueError(f"goal must have shape ({path.shape[1]},) like the hand path's positions, got {g.shape}")
    if not (np.all(np.isfinite(path)) and np.all(np.isfinite(g))):
        raise ValueError("hand_path or goal contains NaN or infinite values")
    if not (np.isfinite(radius) and radius >= 0):
        raise ValueError(f"radius must be a non-negative number, got {radius!r}")
    return path, g


def reached(hand_path, goal, radius=0.05):
    """(True, index of the first position within ``radius`` of the goal), or (False, None)."""
    path, g = _path_goal(hand_path, goal, radius)
    inside = np.flatnonzero(np.linalg.norm(path - g, axis=1) <= radius)
    if inside.size == 0:
        return False, None
    return True, int(inside[0])


def path_efficiency(hand_path, goal, radius=0.05):
    """Straight-line distance start -> first position within ``radius``, over the path length to it.

    The path is measured along the recorded hand positions up to and including the first position
    within radius (later positions are ignored, even if the hand leaves again), so a straight path
    scores exactly 1 although the hand stops up to ``radius`` short of the goal. Returns None if the
    hand never came within radius, and 1.0 if it started there (nothing to travel).
    """
    ok, i = reached(hand_path, goal, radius)
    if not ok:
        return None
    path = np.asarray(hand_path, dtype=float)[: i + 1]
    travelled = float(np.linalg.norm(np.diff(path, axis=0), axis=1).sum())
    if travelled == 0.0:
        return 1.0
    return float(np.linalg.norm(path[-1] - path[0])) / travelled


class Summary:
    """``summarise`` of records given one at a time (``add``), keeping of each only what the summary
    needs, in compact arrays (17 bytes a test), so that a run of any number of tests summarises in
    flat memory; ``result()`` gives the very numbers ``summarise`` gives of the same records (the
    same values in the same order reach ``np.mean``)."""

    def __init__(self):
        self._steps = array.array("q")
        self._steps_success = array.array("q")
        self._efficiencies = array.array("d")
        self.n_tests = 0

    def add(self, record) -> None:
        missing = {"success", "steps", "path_efficiency"} - set(record)
        if missing:
            raise ValueError(f"test record {self.n_tests} lacks {sorted(missing)}")
        self._steps.append(record["steps"])
        if record["success"]:
            self._steps_success.append(record["steps"])
            eff = record["path_efficiency"]
            if eff is not None and not math.isnan(eff):
                self._efficiencies.append(float(eff))
        self.n_tests += 1

    def result(self) -> dict:
        n, good = self.n_tests, len(self._steps_success)
        if not n:
            raise ValueError("summarise needs at least one test record")
        return {
            "n_tests": n,
            "n_success": good,
            "n_failed": n - good,
            "success_rate": good / n,
            "mean_path_efficiency": float(np.mean(self._efficiencies)) if self._efficiencies else None,
            "mean_steps": float(np.mean(self._steps)),
            "mean_steps_success": float(np.mean(self._steps_success)) if good else None,
        }


def summarise(results):
    """Aggregate per-test records (dicts with ``success``, ``steps``, ``path_efficiency``).

    Returns n_tests, n_success, n_failed, success_rate, mean_path_efficiency (over successful tests,
    as the paper reports it; None if none succeeded), mean_steps (over all tests) and
    mean_steps_success (over successful tests; None if none). ``Summary`` gives the same of records
    that come one at a time.
    """
    summary = Summary()
    for r in results:
        summary.add(r)
    return summary.result()
