"""The body changes and the model learns while acting (``xcsf-arm adapt``, issue 14 item 2): the
curves of success rate, path efficiency and prediction error against the movements made since the
change, for four conditions, over several seeds.

- ``learning``: the model trained on the original arm (``base``: trained here, ``base_iterations``,
  or given) carried over to the changed body (``ArmForwardModel.for_changed_body``) and learning
  from every movement it makes while it runs the suite (``tasks.adapt.act_and_learn``: motor noise
  ``noise_deg``; with ``ga=False``, the default, the GA is off while adapting: the classifiers'
  conditions stay, their local models re-fit by RLS; ``ga=True``: XCSF as trained);
- ``frozen``: the same carried-over model, no learning after the change (one evaluation: its curve
  is flat);
- ``scratch_acting``: a fresh model of the changed body (XCSF as trained, GA on: a population must
  be built) learning the same way while acting, babbling where it has no classifier yet;
- ``scratch_babbling``: a fresh model trained on the paper's babbling samples of the changed body
  (``tasks.training.continue_training``: one sample per movement step), the paper's way.

The arm practises on the suite itself (``act_on='suite'``, as the issue puts it) or on random tests
of the changed body (``'random'``: the suite is evaluated on tests never practised).

Every ``eval_every`` movements the suite runs on a frozen copy of each learning model: the suite of
the original arm rebuilt on the changed body (``changed_suite``: for the paper's arm its 78 tests at
the border, goals where the changed hand is; for other arms their 100 random tests drawn on the
changed body), success radius that of the original arm; plus the prediction error on fresh
babbling samples of the changed body (``tasks.training.prediction_error``).
"""
from __future__ import annotations

import logging
import time
from pathlib import Path
from typing import Sequence

import numpy as np

from tasks import adapt, paper_arm, reaching, training
from tasks.body_change import parse_change, write_changed_arm
from tasks.experiments.adapt_conditions import ACT_ON, CONDITIONS
from tasks.learned.forward import ArmForwardModel
from tasks.physics import ArmLike, arm_physics, arm_spec, load_physics
from xcsf._files import write_json
from xcsf.retune import set_learning_params

__all__ = ["GOAL_SUCCESS", "changed_suite", "practice_tests", "adapt_seed", "aggregate", "adapt_experiment"]

log = logging.getLogger(__name__)

#: What the arm may run while it learns (``practice_tests``), and how many random tests.
PRACTICE_SIZE = 200
#: The issue's goal: back to this success rate (at test border 0.3) within 20,000 movements.
GOAL_SUCCESS = 0.95
#: Fresh samples of the prediction error at each evaluation.
ERROR_SAMPLES = 2000
#: ``theta_ga`` while adapting with the GA off: no match set ever waits that long.
GA_OFF = 1e12


def changed_suite(base_arm: ArmLike, changed: ArmLike, test_border: float) -> list:
    """The original arm's suite rebuilt on the changed body (module docstring)."""
    if paper_arm.is_paper_arm(arm_physics(base_arm).spec):
        return reaching.level_tests(test_border, changed)
    return reaching.random_tests(reaching.SUITE_SIZE, test_border, np.random.default_rng(reaching.SUITE_SEED),
                                 arm=changed)


def _point(model, tests, changed, method, radius, seed, steps, t0, plant=None) -> dict:
    e = adapt.evaluate(model, tests, changed, method, radius, plant=plant)
    error = (training.prediction_error(model, ERROR_SAMPLES, np.random.default_rng([seed, 3]))
             if adapt.is_fitted(model) else None)
    return {"steps": int(steps), "success_rate": e["success_rate"], "path_efficiency": e["path_efficiency"],
            "prediction_error": error, "macro": model.n_macro if error is not None else 0, "outcomes": e["outcomes"],
            "wall_s": round(time.perf_counter() - t0, 2)}


def _base_model(seed, base_arm, base_iterations, base_model, out: Path) -> ArmForwardModel:
    if base_model is not None:
        return ArmForwardModel.load(base_model)
    path = out / f"base_seed{seed}.npz"
    if path.is_file():
        model = ArmForwardModel.load(path)
        if model.n_iter == base_iterations and model.info.get("seed") == seed:
            return model
    model = training.train_arm_model(base_iterations, seed, arm=base_arm)
    model.save(path)
    return model


def practice_tests(act_on: str, tests, changed, test_border: float, seed: int) -> list:
    """What the arm runs while it learns: the suite itself (``'suite'``, as the issue puts it), or
    ``PRACTICE_SIZE`` random tests of the changed body drawn per seed (``'random'``: the suite is
    then evaluated on tests the arm never practised)."""
    if act_on == "suite":
        return tests
    return reaching.random_tests(PRACTICE_SIZE, test_border, np.random.default_rng([seed, 4]), arm=changed)


def adapt_seed(seed: int, changed: Path, tests, base: ArmForwardModel, *, steps: int, eval_every: int,
               method: str, noise_deg: float, learn_every: int, ga: bool, radius: float,
               conditions: Sequence[str], out: Path, progress: bool = False, act_on: str = "suite",
               test_border: float = reaching.DEFAULT_TEST_BORDER, plant: dict | None = None) -> dict:
    """One seed's curves (``{condition: [point, ...]}``, a point per evaluation) on the changed body,
    acting and evaluated in ``plant`` (``tasks.adapt.act_and_learn``'s; default kinematic)."""
    physics = load_physics(changed)
    practice = practice_tests(act_on, tests, changed, test_border, seed)
    curves: dict[str, list] = {}
    note = {"change": changed.name, "seed": seed}
    eps0, n_max = base.info.get("eps0"), base.info.get("n_max", 6400)
    train_border = base.info.get("train_border", 0.1)
    for condition in conditions:
        t0 = time.perf_counter()
        curve: list = []

        def record(model, k, *_):
            curve.append(_point(model, tests, changed, method, radius, seed, k, t0, plant))

        if condition in ("learning", "frozen"):
            model = base.for_changed_body(physics, note)
        else:
            model = training.make_arm_model(seed, train_border, n_max, eps0, arm=changed)
        record(model, 0)
        if condition in ("learning", "scratch_acting"):
            if condition == "learning" and not ga:
                set_learning_params(model.xcsf, theta_ga=GA_OFF)
            adapt.act_and_learn(model, physics, practice, steps, np.random.default_rng([seed, 2]), method=method,
                                noise_deg=noise_deg, learn_every=learn_every, every=eval_every, on_step=record,
                                radius=radius, progress=progress, plant=plant)
            if condition == "learning":
                model.save(out / f"adapted_seed{seed}.npz")
        elif condition == "scratch_babbling":
            training.continue_training(model, steps, training.sample_rng(seed), train_border,
                                       callback=record, callback_every=eval_every, progress=progress)
        curves[condition] = curve
        last = curve[-1]
        log.info("seed %d %s: %d steps, success %.3f, path efficiency %s, %.0f s", seed, condition, last["steps"],
                 last["success_rate"], last["path_efficiency"], time.perf_counter() - t0)
    return curves


def _stats(values) -> dict:
    v = np.array([np.nan if x is None else x for x in values], dtype=float)
    ok = v[np.isfinite(v)]
    if not ok.size:
        return {"mean": None, "std": None, "min": None, "max": None}
    return {"mean": float(ok.mean()), "std": float(ok.std()), "min": float(ok.min()), "max": float(ok.max())}


def _first_at_goal(curve) -> int | None:
    """The movements after which the success rate is at the goal and stays there to the end."""
    ok = [p["success_rate"] >= GOAL_SUCCESS for p in curve]
    for i in range(len(ok)):
        if all(ok[i:]):
            return curve[i]["steps"]
    return None


def aggregate(runs: dict[int, dict]) -> dict:
    """Per condition: the evaluation steps, mean/std/min/max over the seeds of success rate, path
    efficiency and prediction error, and per seed the movements after which success stays at the
    goal (``GOAL_SUCCESS``; None: not within the run). The frozen curve is flat: its one point
    stands for every step."""
    out = {}
    seeds = sorted(runs)
    for condition in runs[seeds[0]]:
        curves = [runs[s][condition] for s in seeds]
        n = min(len(c) for c in curves)
        out[condition] = {
            "steps": [curves[0][i]["steps"] for i in range(n)],
            **{key: [_stats([c[i][key] for c in curves]) for i in range(n)]
               for key in ("success_rate", "path_efficiency", "prediction_error")},
            "steps_to_goal": {str(s): _first_at_goal(runs[s][condition]) for s in seeds},
        }
    return out


def adapt_experiment(changes: Sequence[str], out_dir, seeds: Sequence[int] = (0, 1, 2), *,
                     arm: ArmLike = None, base_model=None, base_iterations: int = 60_000,
                     steps: int = 20_000, eval_every: int = 1000, method: str = "pinv", noise_deg: float = 0.5,
                     learn_every: int = 10, ga: bool = False, test_border: float = reaching.DEFAULT_TEST_BORDER,
                     conditions: Sequence[str] = CONDITIONS, act_on: str = "suite", progress: bool = False,
                     command: str | None = None, plant: dict | None = None) -> dict:
    """The whole experiment (module docstring) into ``out_dir``: the changed arm (``changed_arm.xml``),
    the base and adapted models, ``adapt.json`` (configuration, every seed's curves, the aggregate)
    and ``adapt.png``. Returns what ``adapt.json`` holds."""
    parsed = [parse_change(c) for c in changes]
    bad = [c for c in conditions if c not in CONDITIONS]
    if bad or not conditions:
        raise ValueError(f"conditions must be among {CONDITIONS}, got {list(conditions)}")
    for name, v, low in (("steps", steps, 1), ("eval_every", eval_every, 1), ("learn_every", learn_every, 1),
                         ("base_iterations", base_iterations, 1)):
        if int(v) != v or v < low:
            raise ValueError(f"{name} must be an integer >= {low}, got {v!r}")
    if not seeds:
        raise ValueError("adapt_experiment needs at least one seed")
    if act_on not in ACT_ON:
        raise ValueError(f"act_on must be one of {ACT_ON}, got {act_on!r}")
    if base_model is not None and len(seeds) != 1:
        raise ValueError("a given base model is one model: run it with one seed")
    spec = arm_spec(arm)
    if spec.held_joints or spec.hand.kind != "site" or spec.chosen_hand or spec.chosen_joints or spec.joint_ranges:
        raise ValueError(f"the adapt experiment rewrites the arm's file with a changed body, for an arm that is its "
                         f"file's whole chain read with the defaults, its hand a site; {spec.describe()} is not "
                         "(train and reach on it work with --hand and --joints)")
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    base_path = spec.path
    changed = write_changed_arm(base_path, parsed, out / "changed_arm.xml")
    tests = changed_suite(arm, changed, test_border)
    radius = reaching.success_radius(arm)  # the original arm's: the task does not change with the body
    config = {"changes": [str(c) for c in parsed], "arm": str(base_path.name), "seeds": [int(s) for s in seeds],
              "base_iterations": None if base_model is not None else int(base_iterations),
              "base_model": None if base_model is None else str(base_model), "steps": int(steps),
              "eval_every": int(eval_every), "method": method, "noise_deg": float(noise_deg),
              "learn_every": int(learn_every), "ga_while_adapting": bool(ga), "test_border": float(test_border),
              "n_tests": len(tests), "success_radius": radius, "conditions": list(conditions), "act_on": act_on,
              "sample": "midpoint posture, joint change scaled to 0.18 degrees", "command": command}
    if plant and plant.get("plant_mode", "kinematic") != "kinematic":
        config["plant"] = dict(plant)
    runs = {}
    for seed in seeds:
        base = _base_model(int(seed), arm, int(base_iterations), base_model, out)
        base.check_arm(arm_physics(arm).spec)  # a model of the arm that changed, not another
        runs[int(seed)] = adapt_seed(int(seed), changed, tests, base, steps=int(steps), eval_every=int(eval_every),
                                     method=method, noise_deg=noise_deg, learn_every=int(learn_every), ga=ga,
                                     radius=radius, conditions=conditions, out=out, progress=progress,
                                     act_on=act_on, test_border=test_border, plant=plant)
        result = {"config": config, "runs": {str(s): r for s, r in runs.items()}, "aggregate": aggregate(runs)}
        write_json(out / "adapt.json", result, indent=1)  # after every seed: a partial run is usable
    from tasks.plots.adapt import plot_adapt

    plot_adapt(result, out / "adapt.png")
    return result
