"""Reaching-test metrics (paper section 4, SPEC section 3): success, path efficiency, summaries.

A test is a recorded hand path (T, d): the hand positions from the start (row 0) after each step,
d = 2 for a planar arm, 3 in space. "Within radius" means a distance to the goal <= ``radius`` (0.05
arm units in the paper).
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["reached", "path_efficiency", "summarise", "summarise_in_time"]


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


def summarise(results):
    """Aggregate per-test records (dicts with ``success``, ``steps``, ``path_efficiency``).

    Returns n_tests, n_success, n_failed, success_rate, mean_path_efficiency (over successful tests,
    as the paper reports it; None if none succeeded), mean_steps (over all tests) and
    mean_steps_success (over successful tests; None if none).
    """
    records = list(results)
    if not records:
        raise ValueError("summarise needs at least one test record")
    for k, r in enumerate(records):
        missing = {"success", "steps", "path_efficiency"} - set(r)
        if missing:
            raise ValueError(f"test record {k} lacks {sorted(missing)}")
    good = [r for r in records if r["success"]]
    effs = [float(r["path_efficiency"]) for r in good
            if r["path_efficiency"] is not None and not math.isnan(r["path_efficiency"])]
    n = len(records)
    return {
        "n_tests": n,
        "n_success": len(good),
        "n_failed": n - len(good),
        "success_rate": len(good) / n,
        "mean_path_efficiency": float(np.mean(effs)) if effs else None,
        "mean_steps": float(np.mean([r["steps"] for r in records])),
        "mean_steps_success": float(np.mean([r["steps"] for r in good])) if good else None,
    }


def summarise_in_time(records):
    """The continuous plant's measures over per-test records (``tasks.reaching``'s rules in time):
    mean simulated time (all tests), mean time to the goal and mean overshoot (reached tests; None if
    none), the largest peak joint speed, and the mean effort (None for arms not driven by motors)."""
    records = list(records)
    good = [r for r in records if r["success"]]

    def mean(values):
        values = [float(v) for v in values if v is not None]
        return float(np.mean(values)) if values else None

    return {
        "mean_time_s": mean(r["time_s"] for r in records),
        "mean_time_to_goal_s": mean(r["time_to_goal_s"] for r in good),
        "mean_overshoot": mean(r["overshoot"] for r in good),
        "max_peak_joint_speed_deg_s": max(float(r["peak_joint_speed_deg_s"]) for r in records),
        "mean_effort": mean(r.get("effort") for r in records),
    }
