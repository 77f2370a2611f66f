"""Where the reaching suite's per-step time goes: a cProfile of the 78 tests with the pinv and transpose
controllers on a trained arm model, and a low-overhead breakdown of the same runs, for both engines of
``tasks.closed_loop.run_suite``.

Run with the project venv (``arm_timings.py`` saves the model it trains; without one this trains it)::

    nice -n 0 .venv/bin/python benchmarks/profile_suite.py [--model benchmarks/results/arm_model_100k.npz]
        [--methods pinv transpose] [--engines batched sequential] [--border 0.3] [--top 15]
        [--out docs/benchmarks/profile_suite.json]

Engines: ``batched`` (what ``run_suite`` picks for these methods) runs the 78 tests side by side, one
call per step for all running tests (``run_batched``); ``sequential`` runs ``run_episode`` test after
test, one call per test and step.

Per method and engine, two runs of ``run_suite`` on the 78 tests, after an untimed warm-up:

1. under ``cProfile``: the top ``--top`` functions by cumulative and by own time (``pstats``);
   cProfile's cost per Python call inflates Python-heavy code, so its shares lean that way;
2. without the profiler, with timers around the four parts of a step, which cost about 1 us per call:

   - matching: the numba kernel (``xcsf.learning.match_sets`` / ``match_set``: N ellipsoids against
     each posture, or the closest classifiers when compacting), including numba's unboxing of the
     population's arrays (about 5 us per call);
   - match-set arrays: the rest of ``ArmForwardModel.jacobians_batch`` / ``jacobians`` (what
     ``tasks.feeds.ForwardFeed`` calls: checking and
     normalising the postures, gathering the match sets' weights, numerosity and fitness, scaling to
     Jacobians per radian);
   - controller: ``Controller.commands`` / ``__call__`` (input checks, the compiled inversion,
     rescaling to 1.8 degrees);
   - plant: ``tasks.plant.Plant.step_many`` / ``ArmPhysics.move`` (clip, MuJoCo ``mj_kinematics``,
     reading posture and hand);
   - loop overhead: everything else in ``run_batched`` / ``run_episode`` / ``run_suite`` (the episode's
     rules, trajectories, rounding them for the record, path efficiency, summaries).

The shares of the second run are the numbers to quote; the profile shows which functions are inside.
Per step means per test and step (the suite's total steps).

Distance to the arithmetic limit (``limits.py`` for learning): the flops of a step are counted for
the matching (``N_macro (2 k^2 + k)``, as in ``limits.py``) and the Jacobian (per match-set member a
multiply-add per weight, ``2 m (p - 1)``, and the fitness sum), with the mean match-set size over
the suite's postures (a third, counting run); the controller's few hundred flops and MuJoCo's
kinematics are not counted. At the core's multiply-add peak (``limits.peak``) they would take
``us at peak``; ``x peak`` is the measured time per step over it.
"""

from __future__ import annotations

import os

for _k in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMBA_NUM_THREADS"):
    os.environ[_k] = "1"

import argparse
import cProfile
import gc
import io
import pstats
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
for _p in (ROOT, HERE):
    if _p not in sys.path:
        sys.path.insert(0, _p)

from _common import Timers, loadavg, machine_meta, render_table, shown, write_json

DEFAULT_MODEL = os.path.join(HERE, "results", "arm_model_100k.npz")
DEFAULT_OUT = os.path.join(ROOT, "docs", "benchmarks", "profile_suite.json")
PARTS = ("matching", "match-set arrays", "controller", "plant", "loop overhead")
#: the closed loop's engines (``tasks.closed_loop.ENGINES`` without 'auto')
ENGINES = ("batched", "sequential")


def _engine(text: str) -> str:
    """An argparse type: one of ``ENGINES``; 'lockstep', the batched engine's old name, refused naming it."""
    if text == "lockstep":
        raise argparse.ArgumentTypeError("engine 'lockstep' is now 'batched'")
    if text not in ENGINES:
        raise argparse.ArgumentTypeError(f"unknown engine {text!r}; choose from {', '.join(ENGINES)}")
    return text


def load_or_train(path, iterations, seed):
    from tasks.learned.forward import ArmForwardModel
    from tasks.training import train_arm_model

    if path and os.path.exists(path):
        return ArmForwardModel.load(path), "loaded"
    print(f"no model at {path}: training {iterations:,} iterations ...", file=sys.stderr, flush=True)
    model = train_arm_model(iterations, seed, train_border=0.1, n_max=6400)
    if path:
        os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
        model.save(path)
    return model, "trained"


def breakdown(model, method, tests, engine) -> dict:
    from control import inverse
    from tasks.closed_loop import run_suite
    from tasks.physics import ArmPhysics
    from tasks.plant import Plant
    from xcsf import learning

    with Timers(("matching", "jacobians", "controller", "plant")) as t:
        if engine == "batched":  # one call per step for all running tests
            t.wrap(learning, "match_sets", "matching")
            t.wrap(model, "jacobians_batch", "jacobians")  # instance attribute: this model only
            t.wrap(inverse.Controller, "commands", "controller")
            t.wrap(Plant, "step_many", "plant")
        else:  # one call per test and step
            t.wrap(learning, "match_set", "matching")
            t.wrap(model, "jacobians", "jacobians")
            t.wrap(inverse.Controller, "__call__", "controller")
            t.wrap(ArmPhysics, "move", "plant")
        load = os.getloadavg()[0]
        gc.collect()  # a full collection of the previous run's garbage would otherwise land in this one
        w0, c0 = time.perf_counter(), time.process_time()
        s, records = run_suite(model, method, tests, engine=engine)
        wall, cpu = time.perf_counter() - w0, time.process_time() - c0
        tot = dict(t.total)
        calls = dict(t.calls)
    steps = sum(r["steps"] for r in records)
    parts = {"matching": tot["matching"], "match-set arrays": tot["jacobians"] - tot["matching"],
             "controller": tot["controller"], "plant": tot["plant"]}
    parts["loop overhead"] = wall - sum(parts.values())
    return {"method": method, "engine": engine, "wall_s": wall, "cpu_s": cpu, "steps": steps, "calls": calls,
            "us_per_step": 1e6 * wall / max(steps, 1), "loadavg": round(load, 2),
            "n_success": s["n_success"], "n_tests": s["n_tests"],
            "seconds": parts, "us_per_step_by_part": {k: 1e6 * v / max(steps, 1) for k, v in parts.items()},
            "share": {k: v / wall for k, v in parts.items()}}


def mean_match_set(model, method, tests) -> float:
    """Mean match-set size per posture over one batched run of the suite."""
    from tasks.closed_loop import run_suite
    from xcsf import learning

    original, sizes = learning.match_sets, [0, 0]

    def counted(*args, **kw):
        rows, offsets = original(*args, **kw)
        sizes[0] += int(offsets[-1])
        sizes[1] += len(offsets) - 1
        return rows, offsets

    learning.match_sets = counted
    try:
        run_suite(model, method, tests, engine="batched")
    finally:
        learning.match_sets = original
    return sizes[0] / max(sizes[1], 1)


def limit(model, rows, match_size, peak_before) -> dict:
    """Flops of one suite step against the core's multiply-add peak (see the module's docstring),
    the mean of ``peak_before`` (measured before the runs) and the peak now."""
    from limits import _mul_add_chains, peak

    peak_after = peak(_mul_add_chains)
    pop = model.xcsf.population_
    k, m, p = pop.center.shape[1], pop.weights.shape[1], pop.weights.shape[2]
    matching = model.n_macro * (2 * k * k + k)
    jacobian = match_size * (2 * m * (p - 1) + 1)
    top = 0.5 * (peak_before + peak_after)
    out = {"peak_flops_mul_add": top, "peak_before": peak_before, "peak_after": peak_after, "k": k, "m": m, "p": p,
           "mean_match_set": match_size,
           "flops_matching": matching, "flops_jacobian": jacobian, "rows": []}
    for r in rows:
        at_peak = 1e6 * (matching + jacobian) / top
        out["rows"].append({"method": r["method"], "engine": r["engine"], "us_per_step": r["us_per_step"],
                            "us_at_peak": at_peak, "x_peak": r["us_per_step"] / at_peak,
                            "matching_us": r["us_per_step_by_part"]["matching"],
                            "matching_us_at_peak": 1e6 * matching / top})
    return out


def limit_table(lim) -> str:
    head = ["method", "engine", "flops/step", "us/step", "us at peak", "x peak", "matching us (at peak)"]
    flops = lim["flops_matching"] + lim["flops_jacobian"]
    lines = [head] + [[r["method"], r["engine"], f"{flops:,.0f}", f"{r['us_per_step']:.1f}",
                       f"{r['us_at_peak']:.2f}", f"{r['x_peak']:.1f}",
                       f"{r['matching_us']:.1f} ({r['matching_us_at_peak']:.2f})"] for r in lim["rows"]]
    return render_table(lines, left=2)


def profile(model, method, tests, top, engine) -> dict:
    from tasks.closed_loop import run_suite

    prof = cProfile.Profile()
    load = os.getloadavg()[0]
    w0 = time.perf_counter()
    prof.enable()
    _, records = run_suite(model, method, tests, engine=engine)
    prof.disable()
    wall = time.perf_counter() - w0
    texts = {}
    for key in ("cumulative", "tottime"):
        buf = io.StringIO()
        pstats.Stats(prof, stream=buf).strip_dirs().sort_stats(key).print_stats(top)
        texts[key] = _trim(buf.getvalue())
    return {"method": method, "engine": engine, "wall_s": wall, "steps": sum(r["steps"] for r in records),
            "loadavg": round(load, 2), "text": texts}


def _trim(text):
    """pstats output from the column header on (drops the preamble lines)."""
    lines = text.rstrip().splitlines()
    start = next((i for i, row in enumerate(lines) if row.lstrip().startswith("ncalls")), 0)
    head = [row for row in lines[:start] if "function calls" in row]
    return "\n".join(head + lines[start:])


def share_table(rows) -> str:
    head = ["method", "engine", "steps", "us/step", *[f"{p} us (%)" for p in PARTS], "load"]
    lines = [head]
    for r in rows:
        lines.append([r["method"], r["engine"], f"{r['steps']:,}", f"{r['us_per_step']:.0f}",
                      *[f"{r['us_per_step_by_part'][p]:.0f} ({100 * r['share'][p]:.0f}%)" for p in PARTS],
                      f"{r['loadavg']:.2f}"])
    return render_table(lines, left=2)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--model", default=DEFAULT_MODEL)
    ap.add_argument("--iterations", type=int, default=100_000, help="training, if there is no model file")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--methods", nargs="+", default=["pinv", "transpose"])
    ap.add_argument("--engines", nargs="+", default=list(ENGINES), type=_engine, metavar="ENGINE",
                    help=f"the closed loop's engines to time, of {', '.join(ENGINES)}")
    ap.add_argument("--border", type=float, default=0.3)
    ap.add_argument("--top", type=int, default=15)
    ap.add_argument("--out", default=DEFAULT_OUT)
    a = ap.parse_args(argv)

    from tasks.closed_loop import run_suite
    from tasks.reaching import suite_tests

    meta = machine_meta(sys.argv[1:] if argv is None else argv)
    model, how = load_or_train(a.model, a.iterations, a.seed)
    meta.update(model=shown(a.model) if a.model else None, model_source=how, model_iterations=model.n_iter,
                model_macro=model.n_macro, test_border=a.border)
    tests = suite_tests(a.border)
    for method in a.methods:  # warm-up: numba, MuJoCo, numpy paths
        for engine in a.engines:
            run_suite(model, method, tests[:3], max_steps=50, engine=engine)

    from limits import _mul_add_chains, peak
    peak_before = peak(_mul_add_chains)
    profiles, shares = [], []
    for engine in a.engines:
        for method in a.methods:
            print(f"{method}, {engine}: profile ...", file=sys.stderr, flush=True)
            profiles.append(profile(model, method, tests, a.top, engine))
            print(f"{method}, {engine}: breakdown ...", file=sys.stderr, flush=True)
            shares.append(breakdown(model, method, tests, engine))
    lim = limit(model, shares, mean_match_set(model, a.methods[0], tests), peak_before)
    meta["loadavg_end"] = loadavg()
    write_json(a.out, {"meta": meta, "breakdown": shares, "profiles": profiles, "limit": lim})

    print(f"model: {meta['model']} ({how}; {model.n_iter:,} iterations, {model.n_macro:,} macro-classifiers), "
          f"78 tests at test border {a.border:g}")
    for p in profiles:
        for key in ("cumulative", "tottime"):
            print(f"\n=== {p['method']} ({p['engine']}): cProfile, top {a.top} by {key} (profiled run "
                  f"{p['wall_s']:.2f} s, {p['steps']:,} steps, load {p['loadavg']:.2f}) ===")
            print(p["text"][key])
    print("\n=== per-step breakdown without the profiler (wall time) ===")
    print(share_table(shares))
    print(f"\n=== distance to the arithmetic limit (peak {lim['peak_flops_mul_add'] / 1e9:.1f} Gflop/s: "
          f"{lim['peak_before'] / 1e9:.1f} before the runs, {lim['peak_after'] / 1e9:.1f} after; "
          f"k = {lim['k']}, {model.n_macro:,} classifiers, mean match set {lim['mean_match_set']:.0f}) ===")
    print(limit_table(lim))
    print(f"load average (1, 5, 15 min): start {meta['loadavg_start']}, end {meta['loadavg_end']}")
    print(f"\nwritten to {shown(a.out)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
