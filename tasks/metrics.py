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
    needs, in compact arrays (17 bytes a test; 41 in continuous time), so that a run of any number of
    tests summarises in flat memory; ``result()`` gives the very numbers ``summarise`` gives of the
    same records (the same values in the same order reach ``np.mean``).

    Records of the continuous plant (with ``time_s``) add its measures in time: mean simulated time
    (all tests), mean time to the goal and mean overshoot (reached tests; None if none), the largest
    peak joint speed, and the mean effort (None for arms not driven by motors)."""

    def __init__(self):
        self._steps = array.array("q")
        self._steps_success = array.array("q")
        self._efficiencies = array.array("d")
        self.n_tests = 0
        self._in_time = None  # the measures in time, once a record has them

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
        if "time_s" in record:
            self._add_in_time(record)
        self.n_tests += 1

    def _add_in_time(self, record) -> None:
        if self._in_time is None:
            self._in_time = {k: array.array("d") for k in ("time_s", "time_to_goal_s", "overshoot", "effort")}
            self._peak = -math.inf
        t = self._in_time
        t["time_s"].append(float(record["time_s"]))
        if record["success"]:
            for key in ("time_to_goal_s", "overshoot"):
                if record[key] is not None:
                    t[key].append(float(record[key]))
        if record.get("effort") is not None:
            t["effort"].append(float(record["effort"]))
        self._peak = max(self._peak, float(record["peak_joint_speed_deg_s"]))

    def result(self) -> dict:
        n, good = self.n_tests, len(self._steps_success)
        if not n:
            raise ValueError("summarise needs at least one test record")
        out = {
            "n_tests": n,
            "n_success": good,
            "n_failed": n - good,
            "success_rate": good / n,
            "mean_path_efficiency": float(np.mean(self._efficiencies)) if self._efficiencies else None,
            "mean_steps": float(np.mean(self._steps)),
            "mean_steps_success": float(np.mean(self._steps_success)) if good else None,
        }
        if self._in_time is not None:
            t = self._in_time
            mean = lambda values: float(np.mean(values)) if values else None  # noqa: E731
            out.update({"mean_time_s": mean(t["time_s"]), "mean_time_to_goal_s": mean(t["time_to_goal_s"]),
                        "mean_overshoot": mean(t["overshoot"]), "max_peak_joint_speed_deg_s": self._peak,
                        "mean_effort": mean(t["effort"])})
        return out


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
