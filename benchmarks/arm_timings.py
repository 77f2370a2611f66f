"""Wall and CPU times of the arm experiments: controller calls, training, the 78-test suite, and an
estimate of the full Figure 5/6 sweep.

Run with the project venv, on a machine as quiet as you can find::

    nice -n 0 .venv/bin/python benchmarks/arm_timings.py [--iterations 100000] [--early 10000]
        [--n-max 6400] [--seed 0] [--out docs/benchmarks/arm_timings.json]
        [--model benchmarks/results/arm_model_100k.npz] [--skip-controllers]

What is timed (``perf_counter`` and ``process_time``; single thread; numba compiled beforehand by an
untimed warm-up):

1. controllers: the time of one controller call (``controller(J, numerosity, fitness, posture, hand,
   goal)``, input checks and rescaling included; the controller is ``get_method(name).build(context)``
   on the paper's arm, ``tasks.closed_loop.arm_context``) on random arm-sized match sets of
   M = 50, 200, 500 classifiers; for the transpose method also the literal 100-step loop
   (``TransposeInverse.iterate_reference``) and the 100-step loop on 2-vectors that was the
   implementation before the closed form (commit e333886, copied here as ``_transpose_before``);
2. training: ``tasks.training``'s training of the arm model (train border 0.1, N = ``--n-max``,
   seed ``--seed``; the same samples and model as ``train_arm_model(iterations, seed)``), in two
   stretches, 0 -> ``--early`` and ``--early`` -> ``--iterations`` (``continue_training``); also the
   time of drawing ``--iterations`` samples from the kinematic plant alone;
3. suites: ``tasks.closed_loop.run_suite`` on the 78 tests at test border 0.3 and 0.1 with each method
   (zero, transpose, pinv, oracle) on the model after ``--iterations``, and with the three learned
   methods on the model after ``--early`` (models early in learning take more steps and time out
   more, so evaluations are dearer); its default engine (batched for the learned methods, which
   the sweep uses), and for the learned methods on the final model also ``engine='sequential'``
   (the same records, test after test);
4. the Figure 5/6 sweep (``tasks.experiments.arm_runs.fig56_specs`` defaults: 10 runs x 120k iterations,
   evaluation every 10k on 78 tests x 2 test borders x 3 methods): per run, training =
   1.2 x the measured training time, plus 12 evaluations each costing the measured evaluation at
   ``--iterations`` (the estimate asked for); the range uses the early evaluation's cost for the
   first evaluation instead. Sequential (one core) and with two workers (``--jobs 2``, if both cores
   are free).

The trained model is saved to ``--model`` (git-ignored ``benchmarks/results/``) for
``profile_suite.py``. Writes a JSON (``--out``) and prints a table with the load averages.
"""

from __future__ import annotations

import os

for _k in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMBA_NUM_THREADS"):
    os.environ[_k] = "1"

import argparse
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
for _p in (ROOT, HERE):
    if _p not in sys.path:
        sys.path.insert(0, _p)

import numpy as np
from _common import loadavg, machine_meta, render_table, shown, write_json

from control.methods import METHODS as REGISTRY

DEFAULT_OUT = os.path.join(ROOT, "docs", "benchmarks", "arm_timings.json")
DEFAULT_MODEL = os.path.join(HERE, "results", "arm_model_100k.npz")
#: control's methods on a forward model or on none (inverse-xcsf needs an inverse model: its own
#: benchmark is tasks.experiments.inverse_compare; the testbed's mink and planners, tasks.methods, are
#: not timed here)
METHODS = tuple(m for m in REGISTRY if REGISTRY[m].model_kind in (None, "forward"))
#: the learning-curve sweep's methods: the per-step controllers on the learned forward model
SWEEP_METHODS = tuple(m for m in METHODS if REGISTRY[m].model_kind == "forward")
BORDERS = (0.3, 0.1)
SWEEP = {"runs": 10, "iterations": 120_000, "eval_every": 10_000}


class Clock:
    """Wall and CPU seconds of a block: ``with Clock() as c: ...; c.wall, c.cpu``."""

    def __enter__(self):
        self.load = os.getloadavg()[0]
        self._w, self._c = time.perf_counter(), time.process_time()
        return self

    def __exit__(self, *exc):
        self.wall = time.perf_counter() - self._w
        self.cpu = time.process_time() - self._c
        return False


# --------------------------------------------------------------------------------------------------
# 1. controllers


def _transpose_before(J, num, d, rate=0.05, iterations=100):
    """TransposeInverse._raw (radian units) as of commit e333886: the loop on 2-vectors v."""
    W = J
    G = W @ np.swapaxes(W, 1, 2)
    g00, g01, g11 = G[:, 0, 0], G[:, 0, 1], G[:, 1, 1]
    v0 = np.zeros(J.shape[0])
    v1 = np.zeros(J.shape[0])
    for _ in range(iterations):
        r0 = d[0] - (g00 * v0 + g01 * v1)
        r1 = d[1] - (g01 * v0 + g11 * v1)
        v0 = v0 + rate * r0
        v1 = v1 + rate * r1
    u = np.einsum("mij,mi->mj", W, np.stack([v0, v1], axis=1))
    w = num / num.sum()
    return np.degrees(np.tensordot(w, u, axes=(0, 0)))


def _per_call(fn, budget=0.25, repeats=5):
    """Seconds per call (wall, CPU): the best of ``repeats`` batches of about ``budget`` seconds."""
    fn()
    t0 = time.perf_counter()
    n = 0
    while time.perf_counter() - t0 < 0.02:
        fn()
        n += 1
    per_batch = max(1, int(n * budget / 0.02))
    best_w = best_c = float("inf")
    for _ in range(repeats):
        w0, c0 = time.perf_counter(), time.process_time()
        for _ in range(per_batch):
            fn()
        best_w = min(best_w, (time.perf_counter() - w0) / per_batch)
        best_c = min(best_c, (time.process_time() - c0) / per_batch)
    return best_w, best_c


def controller_timings(ms=(50, 200, 500), seed=0) -> list[dict]:
    from control.inverse import TransposeInverse
    from tasks.closed_loop import arm_context, build_controller
    from tasks.physics import load_physics

    context = arm_context(load_physics())
    controllers = {name: build_controller(REGISTRY[name], context) for name in ("zero", "transpose", "pinv")}
    rng = np.random.default_rng(seed)
    posture, hand, goal = np.array([30.0, 60.0, 40.0]), np.array([1.0, 2.0]), np.array([1.5, 1.2])
    d = goal - hand
    rows = []
    for m in ms:
        J = rng.normal(scale=1.2, size=(m, 2, 3))
        num = rng.integers(1, 20, m).astype(float)
        fit = rng.uniform(0.01, 1.0, m)
        ref = TransposeInverse.iterate_reference(J, d, 0.05, 100)
        check = float(np.max(np.abs(TransposeInverse.iterate(J, d, 0.05, 100) - ref)) / np.max(np.abs(ref)))
        cases = {name: (lambda c=c: c(J, num, fit, posture, hand, goal)) for name, c in controllers.items()}
        cases["transpose literal loop (reference)"] = lambda: TransposeInverse.iterate_reference(J, d, 0.05, 100)
        cases["transpose before (e333886)"] = lambda: _transpose_before(J, num, d)
        for name, fn in cases.items():
            load = os.getloadavg()[0]
            w, c = _per_call(fn)
            rows.append({"method": name, "M": m, "us_per_call": w * 1e6, "cpu_us_per_call": c * 1e6,
                         "loadavg": round(load, 2),
                         **({"closed_form_vs_loop_max_rel_diff": check} if name == "transpose" else {})})
    return rows


def controller_table(rows) -> str:
    ms = sorted({r["M"] for r in rows})
    names = list(dict.fromkeys(r["method"] for r in rows))
    by = {(r["method"], r["M"]): r for r in rows}
    head = ["controller call", *[f"M={m} us (cpu)" for m in ms]]
    lines = [head]
    for n in names:
        lines.append([n, *[f"{by[n, m]['us_per_call']:.1f} ({by[n, m]['cpu_us_per_call']:.1f})" for m in ms]])
    before = [by[("transpose before (e333886)", m)]["cpu_us_per_call"] / by[("transpose", m)]["cpu_us_per_call"]
              for m in ms]
    lines.append(["transpose speed-up vs before", *[f"{s:.1f}x" for s in before]])
    return render_table(lines, left=1)


# --------------------------------------------------------------------------------------------------
# 2-4. training, suites, sweep


def _warm_up():
    from tasks.closed_loop import run_suite
    from tasks.reaching import suite_tests
    from tasks.training import train_arm_model

    with Clock() as c:
        m = train_arm_model(2000, seed=99, n_max=100)
        for method in METHODS:
            run_suite(m, method, suite_tests(0.3)[:2], max_steps=20)
    return c.wall


def _suite(model, method, border, engine="auto"):
    import gc

    from tasks.closed_loop import run_suite
    from tasks.reaching import suite_tests

    tests = suite_tests(border)
    gc.collect()  # the previous run's garbage is not this one's cost
    with Clock() as c:
        s, records = run_suite(model, method, tests, engine=engine)
    steps = sum(r["steps"] for r in records)
    if engine == "auto":
        engine = "batched" if REGISTRY[method].model_kind == "forward" else "sequential"
    return {"method": method, "engine": engine, "test_border": border, "wall_s": c.wall, "cpu_s": c.cpu,
            "steps": steps, "us_per_step": 1e6 * c.wall / max(steps, 1),
            "cpu_us_per_step": 1e6 * c.cpu / max(steps, 1), "n_success": s["n_success"],
            "n_tests": s["n_tests"], "outcomes": s["outcomes"], "loadavg": round(c.load, 2)}


def suite_table(rows) -> str:
    lines = [["model", "method", "engine", "border", "wall s", "cpu s", "steps", "us/step", "cpu us/step",
              "reached", "timeouts", "load"]]
    for r in rows:
        lines.append([r["model"], r["method"], r["engine"], f"{r['test_border']:g}", f"{r['wall_s']:.2f}",
                      f"{r['cpu_s']:.2f}",
                      f"{r['steps']:,}", f"{r['us_per_step']:.0f}", f"{r['cpu_us_per_step']:.0f}",
                      f"{r['n_success']}/{r['n_tests']}", str(r["outcomes"].get("timeout", 0)),
                      f"{r['loadavg']:.2f}"])
    return render_table(lines, left=4)


def sweep_estimate(train_s, eval_late_s, eval_early_s, iterations, jobs=(1, 2)) -> dict:
    runs, total, every = SWEEP["runs"], SWEEP["iterations"], SWEEP["eval_every"]
    n_evals = total // every
    train_run = train_s * total / iterations
    run_s = train_run + n_evals * eval_late_s
    alt = train_run + eval_early_s + (n_evals - 1) * eval_late_s
    return {"runs": runs, "iterations": total, "eval_every": every, "evaluations_per_run": n_evals,
            "train_per_run_s": train_run, "eval_per_evaluation_s": eval_late_s,
            "eval_early_s": eval_early_s, "run_s": run_s, "run_s_with_early": alt,
            "sweep_s": {str(j): runs * run_s / j for j in jobs},
            "sweep_s_with_early": {str(j): runs * alt / j for j in jobs}}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--iterations", type=int, default=100_000)
    ap.add_argument("--early", type=int, default=10_000, help="also evaluate here (0: no early evaluation)")
    ap.add_argument("--n-max", type=int, default=6400)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", default=DEFAULT_OUT)
    ap.add_argument("--model", default=DEFAULT_MODEL, help="where to save the trained model ('' : don't)")
    ap.add_argument("--skip-controllers", action="store_true")
    a = ap.parse_args(argv)
    if not 0 <= a.early < a.iterations:
        ap.error("--early must be in [0, --iterations)")

    from tasks.babbling import sample_training_data
    from tasks.training import continue_training, make_arm_model, sample_rng

    meta = machine_meta(sys.argv[1:] if argv is None else argv)
    out = {"meta": meta}
    if not a.skip_controllers:
        print("controllers ...", file=sys.stderr, flush=True)
        out["controllers"] = controller_timings()
        write_json(a.out, out)
    meta["warmup_seconds"] = round(_warm_up(), 3)

    print("sampling ...", file=sys.stderr, flush=True)
    with Clock() as c:
        sample_training_data(a.iterations, 0.1, np.random.default_rng(12345))
    out["sampling"] = {"samples": a.iterations, "wall_s": c.wall, "cpu_s": c.cpu, "loadavg": round(c.load, 2)}

    model = make_arm_model(a.seed, 0.1, a.n_max)
    rng = sample_rng(a.seed)
    stretches, suites = [], []
    early_eval = 0.0
    done = 0
    for stop in ([a.early] if a.early else []) + [a.iterations]:
        print(f"training to {stop:,} ...", file=sys.stderr, flush=True)
        with Clock() as c:
            continue_training(model, stop - done, rng, 0.1)
        stretches.append({"from": done, "to": stop, "wall_s": c.wall, "cpu_s": c.cpu, "loadavg": round(c.load, 2),
                          "macro": model.n_macro, "micro": model.n_micro})
        done = stop
        methods = METHODS if stop == a.iterations else SWEEP_METHODS
        for border in BORDERS:
            for method in methods:
                print(f"  suite {method} border {border:g} ...", file=sys.stderr, flush=True)
                row = {"model": f"{stop // 1000}k", "iterations": stop, **_suite(model, method, border)}
                suites.append(row)
                if stop != a.iterations:
                    early_eval += row["wall_s"]
                elif method in SWEEP_METHODS:  # the same tests test after test, for comparison
                    suites.append({"model": f"{stop // 1000}k", "iterations": stop,
                                   **_suite(model, method, border, "sequential")})
        out.update(training=stretches, suites=suites)
        write_json(a.out, out)
    if a.model:
        os.makedirs(os.path.dirname(os.path.abspath(a.model)), exist_ok=True)
        model.save(a.model)
        meta["model_file"] = shown(a.model)

    train_s = sum(s["wall_s"] for s in stretches)
    train_cpu = sum(s["cpu_s"] for s in stretches)
    late = [r for r in suites if r["iterations"] == a.iterations and r["method"] in SWEEP_METHODS
            and r["engine"] == "batched"]
    eval_late = sum(r["wall_s"] for r in late)
    est = sweep_estimate(train_s, eval_late, early_eval if a.early else eval_late, a.iterations)
    out["sweep_estimate"] = est
    meta["loadavg_end"] = loadavg()
    write_json(a.out, out)

    if "controllers" in out:
        print(controller_table(out["controllers"]))
        print()
    print(f"training {a.iterations:,} iterations (N={a.n_max}, train border 0.1, seed {a.seed}): "
          f"{train_s:.1f} s wall, {train_cpu:.1f} s cpu ({a.iterations / train_cpu:,.0f} it/cpu-s); "
          + ", ".join(f"{s['from']:,}->{s['to']:,}: {s['wall_s']:.1f} s ({s['cpu_s']:.1f} cpu, load "
                      f"{s['loadavg']:.2f}, macro {s['macro']:,})" for s in stretches))
    smp = out["sampling"]
    print(f"  of which drawing the {a.iterations:,} samples from the kinematic plant alone: "
          f"{smp['wall_s']:.2f} s wall, {smp['cpu_s']:.2f} s cpu")
    print()
    print(suite_table(suites))
    print()
    h = 3600.0
    print(f"Figure 5/6 sweep ({est['runs']} runs x {est['iterations'] // 1000}k iterations, "
          f"{est['evaluations_per_run']} evaluations of 78 tests x {len(BORDERS)} borders x "
          f"{len(SWEEP_METHODS)} methods):")
    print(f"  per run: training {est['train_per_run_s']:.0f} s + {est['evaluations_per_run']} x "
          f"{est['eval_per_evaluation_s']:.1f} s evaluation = {est['run_s']:.0f} s "
          f"({est['run_s_with_early']:.0f} s with the first evaluation costing the {a.early // 1000}k model's "
          f"{est['eval_early_s']:.1f} s)")
    print(f"  sweep: {est['sweep_s']['1'] / h:.2f} h on one core, {est['sweep_s']['2'] / h:.2f} h with 2 workers "
          f"(with the early evaluation: {est['sweep_s_with_early']['1'] / h:.2f} h / "
          f"{est['sweep_s_with_early']['2'] / h:.2f} h)")
    print(f"load average (1, 5, 15 min): start {meta['loadavg_start']}, end {meta['loadavg_end']}")
    print(f"\nwritten to {shown(a.out)}" + (f", model to {shown(a.model)}" if a.model else ""))
    return 0


if __name__ == "__main__":
    sys.exit(main())
