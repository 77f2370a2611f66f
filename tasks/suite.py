"""The closed reaching loop and the reaching-suite runner (paper section 4, SPEC section 3).

Per step of ``reach``: read the posture and the hand from MuJoCo (the ``Plant``), take the match
set's local Jacobians at that posture from the model (``model.jacobians(posture_deg)``; method
``'oracle'`` uses MuJoCo's true Jacobian of the ``hand`` site, M = 1), let the controller turn them
into a joint command of 1.8 degrees (``control.inverse``), apply it to the plant. A test ends with
one of these outcomes:

- ``'reached'``: the hand came within ``radius`` (0.05) of the goal;
- ``'timeout'``: ``max_steps`` steps were spent;
- ``'no_model'``: the model has no classifier for the current posture (``NoLocalModel``; only an
  empty population, since XCSF falls back to its closest classifiers);
- ``'stalled'``: the controller returned a zero/degenerate command, or the arm did not move for
  ``STALL_STEPS`` steps in a row (pushing against a joint limit: a deterministic loop would repeat
  the same step for ever; three steps so that the zero-joint method's turns get their chance).

Every outcome is a record, never an exception. Path efficiency is ``tasks.metrics.path_efficiency``:
straight line from the hand's start to the first point within ``radius``, over the path the hand
travelled up to there.

``run_suite`` runs a list of tests with one controller and one plant (built once) and returns a
summary and the per-test records; ``format_table`` renders them; ``save_results`` writes them as JSON
(atomically). The JSON keeps per test the start posture, the goal, success, outcome, steps, path
efficiency and the whole trajectory: joint angles in degrees rounded to 1e-6 and hand positions
rounded to 1e-8 arm units (metrics are computed before rounding).
"""

from __future__ import annotations

import json
import logging
import math
import os
import time
from pathlib import Path
from typing import IO, Any, Protocol, Sequence

import numpy as np

from xcsf._files import write_json
from control.inverse import Controller, NoLocalModel, make_controller
from tasks import arm, metrics
from tasks.reaching import DEFAULT_MAX_STEPS, SUCCESS_RADIUS, ReachTest

__all__ = [
    "METHODS",
    "OUTCOMES",
    "STALL_STEPS",
    "RESULTS_FORMAT",
    "reach",
    "reach_lockstep",
    "run_suite",
    "summarise_records",
    "format_table",
    "save_results",
    "load_results",
]

log = logging.getLogger(__name__)

METHODS = ("zero", "transpose", "pinv", "oracle")
OUTCOMES = ("reached", "timeout", "stalled", "no_model")
ENGINES = ("auto", "lockstep", "sequential")
#: The arm has not moved for this many steps in a row: 'stalled'.
STALL_STEPS = 3
#: Joint change (degrees) below which a step counts as no movement.
_STILL_DEG = 1e-9

RESULTS_FORMAT = "xcsf-arm-reach-results"
RESULTS_VERSION = 1

_POSTURE_DECIMALS = 6
_HAND_DECIMALS = 8


class JacobianSource(Protocol):
    """What ``reach`` needs of a model (an ``ArmForwardModel`` is one)."""

    def jacobians(self, posture_deg: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(J (M, 2, 3) per radian, numerosity (M,), fitness (M,)) at a posture in degrees."""


class BatchJacobianSource(Protocol):
    """What ``reach_lockstep`` needs of a model (an ``ArmForwardModel`` is one)."""

    def jacobians_batch(self, postures_deg: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(J (S, 2, 3) per radian, numerosity (S,), fitness (S,), offsets (n + 1,)) at n postures."""


class _Oracle:
    """The plant's true Jacobian as a one-classifier match set."""

    _one = np.ones(1)

    def __init__(self, plant: arm.Plant):
        self.physics = plant.physics

    def jacobians(self, posture_deg):
        return self.physics.hand_jacobian()[None], self._one, self._one


def _jacobian_source(model, method, plant):
    if method == "oracle":
        return _Oracle(plant)
    if model is None:
        raise ValueError(f"method {method!r} needs a model (only 'oracle' runs without one)")
    if not callable(getattr(model, "jacobians", None)):
        raise TypeError(f"the model must have a jacobians(posture_deg) method (e.g. an ArmForwardModel), "
                        f"got {type(model).__name__}")
    return model


def _check_method(method):
    if method not in METHODS:
        raise ValueError(f"unknown method {method!r}; valid: {', '.join(METHODS)}")


def reach(model: JacobianSource | None, test: ReachTest, method: str, plant_mode: str = "kinematic",
          max_steps: int = DEFAULT_MAX_STEPS, radius: float = SUCCESS_RADIUS, *,
          controller: Controller | None = None, plant: arm.Plant | None = None,
          controller_kwargs: dict | None = None) -> dict:
    """Runs one test in the closed loop; returns its record (see the module docstring).

    ``model``: anything with ``jacobians(posture_deg) -> (J (M,2,3) per radian, numerosity, fitness)``
    (an ``ArmForwardModel``); ignored (may be None) for ``method='oracle'``. ``controller`` and
    ``plant`` may be passed in to reuse them across tests (``run_suite`` does); otherwise they are
    built here (``make_controller(method, **controller_kwargs)``, ``Plant(plant_mode)``). The
    controller is ``reset()`` at the start of the test.

    Record keys: index, start, goal, success, outcome, steps, path_efficiency (None unless
    reached), final_distance, min_distance, postures ((steps+1) x 3 degrees, row 0 the start),
    hand_path ((steps+1) x 2).
    """
    _check_method(method)
    if not isinstance(test, ReachTest):
        raise TypeError(f"test must be a ReachTest, got {type(test).__name__}")
    max_steps = int(max_steps)
    if max_steps < 0:
        raise ValueError(f"max_steps must be >= 0, got {max_steps}")
    if not (math.isfinite(radius) and radius >= 0):
        raise ValueError(f"radius must be a non-negative number, got {radius!r}")
    if plant is None:
        plant = arm.Plant(plant_mode)
    if controller is None:
        controller = make_controller(method, **(controller_kwargs or {}))
    source = _jacobian_source(model, method, plant)
    goal = np.asarray(test.goal, dtype=float)
    controller.reset()

    posture, hand = plant.reset(test.start)
    postures = [posture]
    hands = [hand]
    dist = _distance(hand, goal)
    min_dist = dist
    outcome = "reached" if dist <= radius else None
    still = 0
    steps = 0
    while outcome is None:
        if steps >= max_steps:
            outcome = "timeout"
            break
        try:
            J, num, fit = source.jacobians(posture)
            u = controller(J, num, fit, posture, hand, goal)
        except NoLocalModel:
            outcome = "no_model"
            break
        if not np.asarray(u).any():
            outcome = "stalled"
            break
        new_posture, hand = plant.step(u)
        steps += 1
        moved = max(abs(a - b) for a, b in zip(new_posture.tolist(), posture.tolist()))  # on floats: 3x cheaper
        posture = new_posture
        postures.append(posture)
        hands.append(hand)
        dist = _distance(hand, goal)
        min_dist = min(min_dist, dist)
        if dist <= radius:
            outcome = "reached"
            break
        still = still + 1 if moved < _STILL_DEG else 0
        if still >= STALL_STEPS:
            outcome = "stalled"
    return _record(test, goal, outcome, steps, dist, min_dist, np.array(postures), np.array(hands), radius)


def _distance(hand, goal) -> float:
    """|hand - goal| as ``_distances`` computes it, to the last bit."""
    dx, dy = hand[0] - goal[0], hand[1] - goal[1]
    return math.sqrt(dx * dx + dy * dy)


def _distances(hands, goals) -> np.ndarray:
    d = hands - goals
    return np.sqrt(d[:, 0] * d[:, 0] + d[:, 1] * d[:, 1])


def _record(test, goal, outcome, steps, dist, min_dist, postures, hand_path, radius) -> dict:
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
        "final_distance": float(dist),
        "min_distance": float(min_dist),
        "postures": np.round(postures, _POSTURE_DECIMALS).tolist(),
        "hand_path": np.round(hand_path, _HAND_DECIMALS).tolist(),
    }


def reach_lockstep(model: BatchJacobianSource, tests: Sequence[ReachTest], controller: Controller, plant: arm.Plant,
                   max_steps: int = DEFAULT_MAX_STEPS, radius: float = SUCCESS_RADIUS) -> list[dict]:
    """``reach`` for many tests side by side, step by step: each step asks the model for the match
    sets of all running tests at once (``model.jacobians_batch``), the controller for all their
    commands (``controller.commands``) and the kinematic plant for all their moves
    (``plant.step_many``), so the per-call overhead is paid once per step, not once per test. The
    records are those of ``reach`` with the same controller, bit for bit (tested): each test's
    arithmetic is the same, only the order in which tests take their steps differs.
    """
    tests = list(tests)
    if not all(isinstance(t, ReachTest) for t in tests):
        raise TypeError("tests must be ReachTest objects")
    max_steps = int(max_steps)
    if max_steps < 0:
        raise ValueError(f"max_steps must be >= 0, got {max_steps}")
    if not (math.isfinite(radius) and radius >= 0):
        raise ValueError(f"radius must be a non-negative number, got {radius!r}")
    n = len(tests)
    goals = np.array([np.asarray(t.goal, dtype=float) for t in tests]).reshape(n, 2)
    room = min(max_steps, 255) + 1  # trajectory rows kept; doubled when a test runs longer
    P = np.zeros((n, room, 3))
    H = np.zeros((n, room, 2))
    for i, t in enumerate(tests):
        P[i, 0], H[i, 0] = plant.reset(t.start)
    posture, hand = P[:, 0].copy(), H[:, 0].copy()
    dist = _distances(hand, goals)
    min_dist = dist.copy()
    outcome = np.where(dist <= radius, "reached", "").astype(object)
    steps = np.zeros(n, np.int64)
    still = np.zeros(n, np.int64)
    controller.reset()
    active = np.flatnonzero(outcome == "")
    k = 0  # every running test has taken k steps
    while active.size:
        if k >= max_steps:
            outcome[active] = "timeout"
            break
        J, num, fit, offsets = model.jacobians_batch(posture[active])
        u, has_model = controller.commands(J, num, fit, offsets, posture[active], hand[active], goals[active])
        moving = u.any(axis=1)
        outcome[active[~has_model]] = "no_model"
        outcome[active[has_model & ~moving]] = "stalled"
        go = has_model & moving
        idx, u = active[go], u[go]
        new_posture, new_hand = plant.step_many(posture[idx], u)
        k += 1
        if k == P.shape[1]:
            P = np.concatenate([P, np.zeros_like(P)], axis=1)
            H = np.concatenate([H, np.zeros_like(H)], axis=1)
        steps[idx] = k
        moved = np.max(np.abs(new_posture - posture[idx]), axis=1)
        posture[idx], hand[idx] = new_posture, new_hand
        P[idx, k], H[idx, k] = new_posture, new_hand
        d = _distances(new_hand, goals[idx])
        dist[idx] = d
        min_dist[idx] = np.minimum(min_dist[idx], d)
        reached = d <= radius
        still[idx] = np.where(moved < _STILL_DEG, still[idx] + 1, 0)
        outcome[idx[reached]] = "reached"
        outcome[idx[~reached & (still[idx] >= STALL_STEPS)]] = "stalled"
        active = idx[outcome[idx] == ""]
    return [_record(t, goals[i], outcome[i], steps[i], dist[i], min_dist[i], P[i, :steps[i] + 1],
                    H[i, :steps[i] + 1], radius) for i, t in enumerate(tests)]


def summarise_records(records: Sequence[dict], method: str | None = None, wall_time_s: float | None = None) -> dict:
    """``tasks.metrics.summarise`` plus the count of each outcome (and method, wall time if given)."""
    s = metrics.summarise(records)
    s["outcomes"] = {o: sum(1 for r in records if r["outcome"] == o) for o in OUTCOMES}
    if method is not None:
        s = {"method": method, **s}
    if wall_time_s is not None:
        s["wall_time_s"] = float(wall_time_s)
    return s


def run_suite(model: JacobianSource | None, method: str, tests: Sequence[ReachTest], plant_mode: str = "kinematic",
              max_steps: int = DEFAULT_MAX_STEPS,
              radius: float = SUCCESS_RADIUS, controller_kwargs: dict | None = None,
              stream: IO[str] | None = None, verbose: bool = False,
              title: str | None = None, engine: str = "auto") -> tuple[dict, list[dict]]:
    """Runs every test with one controller and one plant; returns (summary, records).

    ``engine``: 'sequential' runs ``reach`` test after test; 'lockstep' runs them side by side
    (``reach_lockstep``: same records, a fraction of the time); 'auto' (default) takes lockstep where
    it applies (kinematic plant, a model with ``jacobians_batch``, a built-in controller, not the
    oracle) and sequential otherwise.

    Summary: method, n_tests, n_success, n_failed, success_rate, mean_path_efficiency (over the
    successful tests), mean_steps, mean_steps_success, outcomes (count per outcome), wall_time_s.
    With ``stream`` (a text file such as ``sys.stdout``) the table of ``format_table`` is written to
    it (one row per test only with ``verbose``).
    """
    _check_method(method)
    tests = list(tests)
    if not tests:
        raise ValueError("run_suite needs at least one test")
    if engine not in ENGINES:
        raise ValueError(f"engine must be one of {ENGINES}, got {engine!r}")
    plant = arm.Plant(plant_mode)
    controller = make_controller(method, **(controller_kwargs or {}))
    _jacobian_source(model, method, plant)  # fail before the first test, not inside it
    lockstep = (plant_mode == "kinematic" and method != "oracle" and controller.batched
                and callable(getattr(model, "jacobians_batch", None)))
    if engine == "lockstep" and not lockstep:
        raise ValueError("engine 'lockstep' needs a kinematic plant, a model with jacobians_batch (an "
                         "ArmForwardModel) and a method other than 'oracle'")
    t0 = time.perf_counter()
    if lockstep and engine != "sequential":
        records = reach_lockstep(model, tests, controller, plant, int(max_steps), radius)
    else:
        records = [reach(model, t, method, plant_mode, max_steps, radius, controller=controller, plant=plant)
                   for t in tests]
    wall = time.perf_counter() - t0
    summary = summarise_records(records, method, wall)
    log.info("%s: %d/%d reached, path efficiency %s, %.1f s", method, summary["n_success"], summary["n_tests"],
             _fmt(summary["mean_path_efficiency"]), wall)
    if stream is not None:
        stream.write(format_table([summary], records if verbose else None, title=title) + "\n")
        stream.flush()
    return summary, records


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
