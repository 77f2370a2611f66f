"""The paper's arm experiments: Figure 4 (forward-model learning) and Figures 5/6 (reaching during learning).

Figure 4: prediction error and macro-population size over learning, recorded every ``record_every``
(1000) iterations, for each (iterations, compaction) pair (default 120k with compaction at 100k and
500k with compaction at 400k) and each train border (default 0 and 0.1), averaged over runs. The
error is XCSF's online error: the mean, over the samples of each 1000-iteration stretch, of the
system prediction's mean absolute error on a fresh sample before learning from it.

Figures 5/6: every ``eval_every`` (10k) iterations of a run (train border 0.1, compaction at 100k,
120k iterations) the model is frozen and run on the 78 tests for each test border (0.1 and 0.3) and
each method (zero = Figure 5, transpose = Figure 6, pinv = beyond the paper); success rate, mean path
efficiency over the successful tests and mean steps are recorded, then averaged over runs. The
evaluation at the compaction iteration (100k) sees the model just before compaction starts (XCSF
switches at its first learning iteration numbered 100000); the next ones see the compacting model.

Runs are independent: they run in worker processes (``jobs`` workers, spawn start method; a worker that
dies costs only its own run, see ``tasks.experiments.sweep``),
each finished run is written at once to its own JSON file in the output folder (atomically), and a
run whose file already exists (same configuration: the file name carries a hash of it) is loaded
instead of recomputed, so an interrupted experiment resumes. The aggregate (mean and std over runs
per curve) goes to ``fig4.json`` / ``fig56.json`` and a PNG in the paper's layout.

Seeds: run r uses seed ``seed_start + r`` (``train_arm_model``'s seed), the same seeds for every
configuration.
"""

from __future__ import annotations

import hashlib
import json
import logging
import os
import time
from pathlib import Path

import numpy as np

from tasks.plots.learning_curves import plot_fig4, plot_fig56
from xcsf._files import write_json

from . import sweep

__all__ = [
    "FIG4_CONFIGS",
    "FIG4_TRAIN_BORDERS",
    "FIG56_METHODS",
    "FIG56_TEST_BORDERS",
    "fig4_specs",
    "fig56_specs",
    "run_fig4",
    "run_fig56",
    "run_specs",
    "aggregate_fig4",
    "aggregate_fig56",
    "figure4",
    "figure56",
]

log = logging.getLogger(__name__)

#: (iterations, compaction iteration) pairs of Figure 4a and 4b.
FIG4_CONFIGS = ((120_000, 100_000), (500_000, 400_000))
FIG4_TRAIN_BORDERS = (0.0, 0.1)
FIG56_METHODS = ("zero", "transpose", "pinv")
FIG56_TEST_BORDERS = (0.1, 0.3)

RUN_FORMAT = "xcsf-arm-experiment-run"
AGG_FORMAT = "xcsf-arm-experiment"
VERSION = 1


# --------------------------------------------------------------------------------------------------
# run specifications


def _spec(kind: str, seed: int, **config) -> dict:
    """A run: its kind, seed, configuration and file name (which carries a hash of kind + config)."""
    key = json.dumps({"kind": kind, **config}, sort_keys=True)
    digest = hashlib.sha1(key.encode()).hexdigest()[:8]
    if kind == "fig4":
        stem = f"fig4-it{config['iterations']}-c{config['compaction']}-b{config['train_border']:g}"
    else:
        stem = f"fig56-it{config['iterations']}-c{config['compaction']}-b{config['train_border']:g}"
    return {"kind": kind, "seed": int(seed), "config": config, "name": f"{stem}-{digest}-seed{seed}.json"}


def _compaction(c):
    if c is None:
        return None
    if int(c) < 0:
        raise ValueError(f"the compaction iteration must be >= 0 (or None: never), got {c}")
    return int(c)


def _positive(name, v):
    if int(v) < 1:
        raise ValueError(f"{name} must be >= 1, got {v}")
    return int(v)


def _border(name, b):
    b = float(b)
    if not 0.0 <= b < 0.5:
        raise ValueError(f"{name} must be a fraction in [0, 0.5), got {b:g}")
    return b


def _arm_entry(config: dict, arm) -> dict:
    """Adds the arm (its file name if shipped, else its absolute path) to a run's configuration,
    only for arms other than the paper's, so that the paper's runs keep their file names."""
    if arm is not None:
        from tasks import paper_arm
        from tasks.learned.record import record_arm
        from tasks.physics import arm_physics

        physics = arm_physics(arm)
        if not paper_arm.is_paper_arm(physics.spec):
            config["arm"] = record_arm(physics)["file"]
    return config


def _arm_of(config: dict):
    """The arm of a run's configuration: a path, or None for the paper's."""
    if "arm" not in config:
        return None
    from tasks.arms import model_path

    path = Path(config["arm"])
    return path if path.is_absolute() else model_path(path.name)


def fig4_specs(runs: int = 10, configs=FIG4_CONFIGS, train_borders=FIG4_TRAIN_BORDERS, seed_start: int = 0,
               n_max: int = 6400, record_every: int = 1000, xcsf_kwargs: dict | None = None,
               arm=None) -> list[dict]:
    """The runs of Figure 4: every (iterations, compaction) pair x train border x seed, on ``arm``
    (an MJCF path; None: the paper's arm)."""
    _check_counts(runs, seed_start)
    specs = []
    for iterations, compaction in configs:
        for border in train_borders:
            config = {"iterations": _positive("iterations", iterations), "compaction": _compaction(compaction),
                      "train_border": _border("train border", border), "n_max": _positive("n_max", n_max),
                      "record_every": _positive("record_every", record_every),
                      "xcsf_kwargs": _with_kind(xcsf_kwargs)}
            config = _arm_entry(config, arm)
            specs += [_spec("fig4", seed_start + r, **config) for r in range(runs)]
    return specs


def fig56_specs(runs: int = 10, iterations: int = 120_000, compaction: int | None = 100_000,
                eval_every: int = 10_000, train_border: float = 0.1, test_borders=FIG56_TEST_BORDERS,
                methods=FIG56_METHODS, seed_start: int = 0, n_max: int = 6400, max_steps: int = 1000,
                record_every: int = 1000, xcsf_kwargs: dict | None = None, arm=None) -> list[dict]:
    """The runs of Figures 5/6: one per seed, each evaluated on every test border with every method,
    on ``arm`` (an MJCF path; None: the paper's arm, its 78 tests; another arm: its suite)."""
    _check_counts(runs, seed_start)
    from control.methods import METHODS

    bad = [m for m in methods if m not in METHODS]
    if bad or not methods:
        raise ValueError(f"unknown or no methods {bad}; valid: {', '.join(METHODS)}")
    inverse = [m for m in methods if METHODS[m].model_kind == "inverse"]
    if inverse:
        raise ValueError(f"the runs train forward models; {', '.join(inverse)} needs an inverse model (its "
                         "learning curve: python -m tasks.experiments.inverse_compare)")
    if not test_borders:
        raise ValueError("at least one test border is needed")
    config = {"iterations": _positive("iterations", iterations), "compaction": _compaction(compaction),
              "eval_every": _positive("eval_every", eval_every),
              "train_border": _border("train border", train_border),
              "test_borders": [_border("test border", b) for b in test_borders],
              "methods": list(methods), "n_max": _positive("n_max", n_max),
              "max_steps": _positive("max_steps", max_steps),
              "record_every": _positive("record_every", record_every), "xcsf_kwargs": _with_kind(xcsf_kwargs)}
    config = _arm_entry(config, arm)
    return [_spec("fig56", seed_start + r, **config) for r in range(runs)]


def _with_kind(xcsf_kwargs):
    """The XCSF keywords of a run, with the compaction kind always named (XCSF's default unless
    given): it is part of each run's file name, so runs of another kind are not taken for these."""
    from xcsf import XCSF

    return {"compaction": XCSF().compaction, **dict(xcsf_kwargs or {})}


def _check_counts(runs, seed_start):
    if int(runs) < 1:
        raise ValueError(f"runs must be >= 1, got {runs}")
    if int(seed_start) < 0:
        raise ValueError(f"the first seed must be >= 0, got {seed_start}")


# --------------------------------------------------------------------------------------------------
# one run (these run in worker processes)


#: how often (iterations) and on how many postures Figure 4 runs measure the share of postures
#: that no classifier's condition contains (uniform inside the train border, a fixed draw)
UNMATCHED_EVERY, UNMATCHED_POSTURES = 10_000, 2000


def _curve_recorder(curve, train_border=None, last=None):
    """Callback appending to ``curve``; with ``train_border``, also the share of unmatched postures
    every ``UNMATCHED_EVERY`` iterations and at iteration ``last`` (None in between)."""
    postures = []
    if train_border is not None:
        curve["unmatched"] = []

    def record(model, iteration, errors):
        if train_border is not None and not postures:  # the model's arm: as many joints as its context
            rng = np.random.default_rng(12345)
            postures.append(train_border + (1 - 2 * train_border) * rng.random((UNMATCHED_POSTURES,
                                                                                 model.xcsf.n_context_)))
        curve["iterations"].append(int(iteration))
        curve["error"].append(float(np.mean(errors)) if len(errors) else float("nan"))
        curve["macro"].append(model.n_macro)
        curve["micro"].append(model.n_micro)
        if postures:
            due = iteration % UNMATCHED_EVERY == 0 or iteration == last
            curve["unmatched"].append(float(np.mean(model.xcsf.match_counts(postures[0]) == 0)) if due else None)
    return record


def run_fig4(spec: dict) -> dict:
    """Trains one model and records its learning curve (online error, macro/micro size)."""
    from tasks.training import train_arm_model

    c = spec["config"]
    curve = {"iterations": [], "error": [], "macro": [], "micro": []}
    t0 = time.perf_counter()
    model = train_arm_model(c["iterations"], spec["seed"], train_border=c["train_border"], n_max=c["n_max"],
                            compaction_iteration=c["compaction"],
                            callback=_curve_recorder(curve, c["train_border"], c["iterations"]),
                            callback_every=c["record_every"], arm=_arm_of(c), **c["xcsf_kwargs"])
    return {"curve": curve, "final": model.summary(), "wall_time_s": time.perf_counter() - t0}


def run_fig56(spec: dict) -> dict:
    """Trains one model, pausing every ``eval_every`` iterations to run the reaching suites."""
    from tasks.closed_loop import run_suite
    from tasks.reaching import suite_tests
    from tasks.training import continue_training, make_arm_model, sample_rng

    c = spec["config"]
    seed = spec["seed"]
    # the same model and sample stream as train_arm_model(seed=seed), trained in stretches
    arm = _arm_of(c)
    model = make_arm_model(seed, c["train_border"], c["n_max"], compaction_iteration=c["compaction"], arm=arm,
                           **c["xcsf_kwargs"])
    rng = sample_rng(seed)
    tests = {b: suite_tests(b, arm) for b in c["test_borders"]}
    curve = {"iterations": [], "error": [], "macro": [], "micro": []}
    record = _curve_recorder(curve)
    evals = {"iterations": [], "macro": [], "micro": [],
             "results": {m: {f"{b:g}": {"success_rate": [], "path_efficiency": [], "mean_steps": [],
                                        "outcomes": []}
                             for b in c["test_borders"]} for m in c["methods"]}}
    t0 = time.perf_counter()
    eval_time = 0.0
    done = 0
    while done < c["iterations"]:
        n = min(c["eval_every"], c["iterations"] - done)
        continue_training(model, n, rng, c["train_border"], callback=record, callback_every=c["record_every"])
        done += n
        t1 = time.perf_counter()
        evals["iterations"].append(model.n_iter)
        evals["macro"].append(model.n_macro)
        evals["micro"].append(model.n_micro)
        for method in c["methods"]:
            for b in c["test_borders"]:
                s, _ = run_suite(model, method, tests[b], max_steps=c["max_steps"], arm=arm)
                slot = evals["results"][method][f"{b:g}"]
                slot["success_rate"].append(s["success_rate"])
                slot["path_efficiency"].append(s["mean_path_efficiency"])
                slot["mean_steps"].append(s["mean_steps"])
                slot["outcomes"].append(s["outcomes"])
        eval_time += time.perf_counter() - t1
    return {"curve": curve, "evaluations": evals, "final": model.summary(),
            "wall_time_s": time.perf_counter() - t0, "eval_time_s": eval_time}


_RUNNERS = {"fig4": run_fig4, "fig56": run_fig56}


def _execute(spec: dict) -> dict:
    """Worker: one run of ``spec``, as the record its file holds (the testbed's progress messages
    held back while it runs, and let through again after: a serial sweep runs in the caller's process)."""
    logger = logging.getLogger("tasks")
    level = logger.level
    logger.setLevel(logging.WARNING)
    try:
        result = _RUNNERS[spec["kind"]](spec)
    finally:
        logger.setLevel(level)
    return {"format": RUN_FORMAT, "version": VERSION, **spec, **result}


def _file_name(spec: dict) -> str:
    return spec["name"]


def _load_done(spec: dict, path: Path) -> dict | None:
    return _load_run(path, spec)


def _load_run(path: Path, spec: dict) -> dict | None:
    """The run stored at ``path`` if it is a complete run of ``spec``; None otherwise."""
    try:
        data = json.loads(path.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError):
        return None
    if (not isinstance(data, dict) or data.get("format") != RUN_FORMAT or data.get("kind") != spec["kind"]
            or data.get("seed") != spec["seed"] or data.get("config") != spec["config"]):
        return None
    return data


def run_specs(specs, out_dir, jobs: int | None = None, progress: bool = True):
    """Runs every spec whose file is not in ``out_dir`` yet; returns (runs, stats).

    ``runs``: every run's data in spec order (loaded or computed). ``stats``: {"computed": [names],
    "skipped": [names]}. ``jobs`` workers (default ``os.cpu_count()``); ``jobs=1`` runs in this
    process. The runner is ``tasks.experiments.sweep.run_sweep``: a run that fails is logged and
    the others go on; then RuntimeError names the failures (a rerun resumes).
    """
    jobs = int(jobs) if jobs else (os.cpu_count() or 1)
    if jobs < 1:
        raise ValueError(f"jobs must be >= 1, got {jobs}")
    backend = "serial" if jobs == 1 or len(specs) == 1 else "process"
    return sweep.run_sweep(specs, _execute, out_dir, _file_name, _load_done, backend=backend, jobs=jobs,
                           progress=progress)


# --------------------------------------------------------------------------------------------------
# aggregation


def _same_grid(runs, key):
    grids = {tuple(key(r)) for r in runs}
    if len(grids) != 1:
        raise ValueError("runs of one configuration were recorded at different iterations")
    return list(grids.pop())


def aggregate_fig4(runs) -> dict:
    """{"format", "figure": 4, "curves": [one per (iterations, compaction, train border)]}."""
    groups = {}
    for r in runs:
        c = r["config"]
        groups.setdefault((c["iterations"], c["compaction"], c["train_border"], c.get("arm")), []).append(r)
    curves = []
    for (iterations, compaction, border, arm), rs in groups.items():
        curves.append({**({"arm": arm} if arm is not None else {}),
            "iterations_total": iterations, "compaction": compaction, "train_border": border, "n_runs": len(rs),
            "seeds": [r["seed"] for r in rs],
            "iterations": _same_grid(rs, lambda r: r["curve"]["iterations"]),
            "error": sweep.curve_stats([r["curve"]["error"] for r in rs]),
            "macro": sweep.curve_stats([r["curve"]["macro"] for r in rs]),
            "micro": sweep.curve_stats([r["curve"]["micro"] for r in rs]),
            **({"unmatched": sweep.curve_stats([r["curve"]["unmatched"] for r in rs])}
               if all("unmatched" in r["curve"] for r in rs) else {}),
        })
    return {"format": AGG_FORMAT, "version": VERSION, "figure": 4, "curves": curves}


def aggregate_fig56(runs) -> dict:
    """{"format", "figure": "5/6", "iterations", "macro", "results": {method: {border: curves}}, ...}."""
    if not runs:
        raise ValueError("no runs to aggregate")
    c = runs[0]["config"]
    for r in runs:
        if r["config"] != c:
            raise ValueError("Figure 5/6 runs with different configurations cannot be averaged together")
    results = {}
    for method in c["methods"]:
        results[method] = {}
        for b in c["test_borders"]:
            key = f"{b:g}"
            slots = [r["evaluations"]["results"][method][key] for r in runs]
            results[method][key] = {m: sweep.curve_stats([s[m] for s in slots])
                                    for m in ("success_rate", "path_efficiency", "mean_steps")}
    return {"format": AGG_FORMAT, "version": VERSION, "figure": "5/6", "config": c, "n_runs": len(runs),
            "seeds": [r["seed"] for r in runs],
            "iterations": _same_grid(runs, lambda r: r["evaluations"]["iterations"]),
            "macro": sweep.curve_stats([r["evaluations"]["macro"] for r in runs]),
            "error_curve": {"iterations": _same_grid(runs, lambda r: r["curve"]["iterations"]),
                            "error": sweep.curve_stats([r["curve"]["error"] for r in runs])},
            "results": results}


# --------------------------------------------------------------------------------------------------
# plots


def figure4(out_dir, runs: int = 10, configs=FIG4_CONFIGS, train_borders=FIG4_TRAIN_BORDERS, seed_start: int = 0,
            jobs: int | None = None, n_max: int = 6400, record_every: int = 1000, progress: bool = True,
            xcsf_kwargs: dict | None = None, arm=None):
    """Runs (or resumes) Figure 4 in ``out_dir`` (on ``arm``; None: the paper's); writes fig4.json
    and fig4.png there.

    Returns (aggregate, stats) with stats as in ``run_specs``.
    """
    specs = fig4_specs(runs, configs, train_borders, seed_start, n_max, record_every, xcsf_kwargs, arm)
    results, stats = run_specs(specs, out_dir, jobs, progress)
    agg = aggregate_fig4(results)
    out = Path(out_dir)
    write_json(out / "fig4.json", agg)
    plot_fig4(agg, out / "fig4.png")
    return agg, stats


def figure56(out_dir, runs: int = 10, iterations: int = 120_000, compaction: int | None = 100_000,
             eval_every: int = 10_000, train_border: float = 0.1, test_borders=FIG56_TEST_BORDERS,
             methods=FIG56_METHODS, seed_start: int = 0, jobs: int | None = None, n_max: int = 6400,
             max_steps: int = 1000, record_every: int = 1000, progress: bool = True,
             xcsf_kwargs: dict | None = None, arm=None):
    """Runs (or resumes) Figures 5/6 in ``out_dir`` (on ``arm``; None: the paper's arm and its 78
    tests; another arm: its suite): learning curve (error, population) and success rate and path
    efficiency during learning; writes fig56.json and fig56.png there.

    Returns (aggregate, stats) with stats as in ``run_specs``.
    """
    specs = fig56_specs(runs, iterations, compaction, eval_every, train_border, test_borders, methods,
                        seed_start, n_max, max_steps, record_every, xcsf_kwargs, arm)
    results, stats = run_specs(specs, out_dir, jobs, progress)
    agg = aggregate_fig56(results)
    out = Path(out_dir)
    write_json(out / "fig56.json", agg)
    plot_fig56(agg, out / "fig56.png")
    return agg, stats
