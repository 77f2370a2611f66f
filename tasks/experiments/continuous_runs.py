"""The continuous plant's experiments (issue 25), behind ``xcsf-experiments continuous`` and
``xcsf-experiments continuous-curves``.

- ``plant_table``: per arm, its learned forward model (trained kinematically, the paper's way, and
  kept in ``models``: a rerun reuses it) and each method (default pinv on the learned model, the
  oracle and mink on the true kinematics) on the arm's suite at test border 0.3, in the kinematic
  plant and in the continuous plant at each control rate, the same tests throughout: success, path
  efficiency, steps and, in continuous time, the time to the goal, the overshoot, the peak joint
  speed and the effort of a motor-driven arm.
- ``learning_curves``: the paper's arm trained kinematically and trained in the continuous plant
  (babbling in time, ``tasks.babbling``), each evaluated every ``eval_every`` iterations by pinv
  controlling it in the continuous plant on the 78 tests; ``runs`` seeds per condition, mean and
  min-max.
"""
from __future__ import annotations

import logging
import time
from pathlib import Path
from typing import Sequence

import numpy as np

from tasks.arms import named_arm

# MuJoCo, dm_control and numba are imported by the functions that run the experiments, not here:
# ``xcsf-experiments`` builds its parser from DEFAULT_ARMS/METHODS/RATES before a command is chosen.

__all__ = ["DEFAULT_ARMS", "DEFAULT_METHODS", "DEFAULT_RATES", "plant_table", "format_plant_table",
           "learning_curves", "format_curves"]

log = logging.getLogger(__name__)

#: The arms of the table: the paper's, the shipped 3-D ones, dm_control's reacher (torque motors).
DEFAULT_ARMS = ("planar", "4dof", "7dof", "dm_control:reacher")
DEFAULT_METHODS = ("pinv", "oracle", "mink")
DEFAULT_RATES = (25.0, 50.0, 100.0)
#: Iterations of each arm's model: the main job's 60k for the paper's arm, 200k for the others.
PAPER_ITERATIONS, OTHER_ITERATIONS = 60_000, 200_000

_KEYS = ("n_success", "n_tests", "mean_path_efficiency", "mean_steps", "mean_time_to_goal_s", "mean_overshoot",
         "max_peak_joint_speed_deg_s", "mean_effort", "wall_time_s")


def _arm(name: str):
    from tasks.arm_spec import ArmSpec

    if name == "planar":
        return None, "planar"
    path, choices = named_arm(name)
    return ArmSpec.from_mjcf(path, **choices), name


def _model(name: str, spec, folder: Path, seed: int):
    from tasks.learned import load_model
    from tasks.training import train_arm_model

    iterations = PAPER_ITERATIONS if spec is None else OTHER_ITERATIONS
    path = folder / f"{name.replace(':', '_')}-{iterations}-s{seed}.npz"
    if path.is_file():
        return load_model(path, "forward"), path
    model = train_arm_model(iterations, seed, arm=spec)
    folder.mkdir(parents=True, exist_ok=True)
    model.save(path)
    return model, path


def plant_table(arms: Sequence[str] = DEFAULT_ARMS, methods: Sequence[str] = DEFAULT_METHODS,
                rates: Sequence[float] = DEFAULT_RATES, models: str | Path = "results/continuous/models",
                seed: int = 0, test_border: float | None = None, progress: bool = False,
                out: str | Path | None = None) -> dict:
    """The table of the module docstring: {"config", "arms": {arm: {"model", "rows": [row, ...]}}}, a
    row per method and plant (and rate), each the suite's summary entries of ``_KEYS``. Written to
    ``out`` (JSON) after every arm, when given; ``test_border`` None: the suite's."""
    from tasks import reaching
    from tasks.closed_loop import run_suite
    from tasks.methods import get_method
    from tasks.physics import load_physics
    from xcsf._files import write_json

    test_border = reaching.DEFAULT_TEST_BORDER if test_border is None else test_border
    result = {"config": {"arms": list(arms), "methods": list(methods), "rates_hz": [float(r) for r in rates],
                         "seed": seed, "test_border": test_border,
                         "iterations": {"planar": PAPER_ITERATIONS, "others": OTHER_ITERATIONS}},
              "arms": {}}
    for name in arms:
        spec, label = _arm(name)
        model, path = _model(label, spec, Path(models), seed)
        tests = reaching.suite_tests(test_border, spec)
        physics = load_physics(spec) if spec is not None else load_physics()
        rows = []
        for method in methods:
            needs = get_method(method).needs_model
            for plant, rate in [("kinematic", None)] + [("continuous", r) for r in rates]:
                if plant != "kinematic" and physics.drive is None:
                    continue
                kwargs = {"plant_mode": plant} if rate is None else {"plant_mode": plant, "control_rate": rate}
                if rate is not None and rate * physics.model.ptr.opt.timestep > 1.0 + 1e-9:
                    rows.append({"method": method, "plant": plant, "control_rate_hz": rate,
                                 "skipped": f"faster than the arm's physics (time step "
                                            f"{physics.model.ptr.opt.timestep:g} s)"})
                    continue
                t0 = time.perf_counter()
                summary, _ = run_suite(model if needs else None, method, tests, arm=spec, trajectories=False,
                                       progress=progress, **kwargs)
                row = {"method": method, "plant": plant, "control_rate_hz": rate,
                       **{k: summary.get(k) for k in _KEYS}}
                row["wall_time_s"] = time.perf_counter() - t0
                rows.append(row)
                log.info("%s %s %s %s: %d/%d", label, method, plant, rate, row["n_success"], row["n_tests"])
        result["arms"][label] = {"model": str(path), "model_iterations": model.n_iter, "macro": model.n_macro,
                                 "drive": type(physics.drive).__name__ if physics.drive else None, "rows": rows}
        if out is not None:
            write_json(out, result, indent=1, make_folder=True)
    return result


def _f(x, spec):
    return "-" if x is None else format(x, spec)


def format_plant_table(result: dict) -> str:
    """The markdown table of ``plant_table``'s result."""
    lines = ["| arm | method | plant | reached | path eff | steps | time to goal s | overshoot | peak deg/s |"
             " effort |", "|---|---|---|---|---|---|---|---|---|---|"]
    for arm, entry in result["arms"].items():
        for r in entry["rows"]:
            plant = r["plant"] if r["control_rate_hz"] is None else f"{r['control_rate_hz']:g} Hz"
            if "skipped" in r:
                lines.append(f"| {arm} | {r['method']} | {plant} | {r['skipped']} | | | | | | |")
                continue
            lines.append(f"| {arm} | {r['method']} | {plant} | {r['n_success']}/{r['n_tests']} | "
                         f"{_f(r['mean_path_efficiency'], '.3f')} | {r['mean_steps']:.1f} | "
                         f"{_f(r['mean_time_to_goal_s'], '.2f')} | {_f(r['mean_overshoot'], '.4f')} | "
                         f"{_f(r['max_peak_joint_speed_deg_s'], '.0f')} | {_f(r['mean_effort'], '.3g')} |")
    return "\n".join(lines)


# --------------------------------------------------------------------------------------------------
# learning curves


CONDITIONS = ("kinematic", "continuous")


def _curve(condition: str, seed: int, iterations: int, eval_every: int, rate: float, tests) -> list[dict]:
    from tasks.closed_loop import run_suite
    from tasks.training import continue_training, make_arm_model, sample_rng

    model = make_arm_model(seed, plant_mode=condition, control_rate=rate if condition == "continuous" else None)
    rng = sample_rng(seed)
    points, done = [], 0
    while done < iterations:
        step = min(eval_every, iterations - done)
        continue_training(model, step, rng, plant_mode=condition)
        done += step
        summary, _ = run_suite(model, "pinv", tests, plant_mode="continuous", control_rate=rate, trajectories=False)
        points.append({"iteration": model.n_iter, "success_rate": summary["success_rate"],
                       "path_efficiency": summary["mean_path_efficiency"],
                       "time_to_goal_s": summary["mean_time_to_goal_s"], "macro": model.n_macro})
    return points


def learning_curves(runs: int = 5, iterations: int = 100_000, eval_every: int = 10_000, rate: float = 50.0,
                    test_border: float | None = None, out: str | Path | None = None,
                    progress: bool = False) -> dict:
    """The curves of the module docstring: {"config", "runs": {condition: [[point, ...] per seed]},
    "aggregate": {condition: {key: {"mean", "min", "max"} per evaluation}}}; written to ``out``;
    ``test_border`` None: the suite's."""
    from tasks import reaching
    from xcsf._files import write_json

    test_border = reaching.DEFAULT_TEST_BORDER if test_border is None else test_border
    tests = reaching.suite_tests(test_border)
    result = {"config": {"runs": runs, "iterations": iterations, "eval_every": eval_every, "control_rate_hz": rate,
                         "test_border": test_border, "method": "pinv", "evaluated_in": "continuous"},
              "runs": {c: [] for c in CONDITIONS}}
    bar = None
    if progress:
        from tqdm.auto import tqdm
        bar = tqdm(total=runs * len(CONDITIONS), unit="run", desc="curves")
    for seed in range(runs):
        for condition in CONDITIONS:
            result["runs"][condition].append(_curve(condition, seed, iterations, eval_every, rate, tests))
            if bar is not None:
                bar.update(1)
            result["aggregate"] = _aggregate(result["runs"])
            if out is not None:
                write_json(out, result, indent=1, make_folder=True)
    if bar is not None:
        bar.close()
    return result


def _aggregate(runs: dict) -> dict:
    out = {}
    for condition, curves in runs.items():
        if not curves:
            continue
        n = min(len(c) for c in curves)
        agg = {"iteration": [curves[0][k]["iteration"] for k in range(n)]}
        for key in ("success_rate", "path_efficiency", "time_to_goal_s"):
            values = np.array([[np.nan if c[k][key] is None else c[k][key] for k in range(n)] for c in curves])
            agg[key] = [{"mean": _nan(np.nanmean(v)), "min": _nan(np.nanmin(v)), "max": _nan(np.nanmax(v))}
                        if not np.all(np.isnan(v)) else {"mean": None, "min": None, "max": None} for v in values.T]
        out[condition] = agg
    return out


def _nan(x) -> float | None:
    return None if np.isnan(x) else float(x)


def format_curves(result: dict) -> str:
    """The last evaluation of each condition, one line each."""
    lines = [f"pinv in the continuous plant at {result['config']['control_rate_hz']:g} Hz, "
             f"{result['config']['runs']} runs, the model trained in the plant named:"]
    for condition, agg in result["aggregate"].items():
        s, e, t = agg["success_rate"][-1], agg["path_efficiency"][-1], agg["time_to_goal_s"][-1]
        lines.append(f"  {condition:<10} at {agg['iteration'][-1]} iterations: success {s['mean']:.3f} "
                     f"(min {s['min']:.3f}), path efficiency {_f(e['mean'], '.4f')}, time to goal "
                     f"{_f(t['mean'], '.3f')} s")
    return "\n".join(lines)
