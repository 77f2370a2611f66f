"""Peak memory of a long learning run, from the operating system's accounting.

Run with the project venv::

    .venv/bin/python benchmarks/memory.py [--iterations 500000] [--n-max 6400] [--problem sin2]
        [--seed 0] [--out docs/benchmarks/memory.json]

Each measurement is a fresh child process (``python benchmarks/memory.py --child ...``); the parent
waits for it with ``os.wait4`` and reads the child's ``ru_maxrss`` (peak resident set, KiB on
Linux) from the kernel's resource usage of exactly that process. Three children, one at a time:

1. ``baseline``: imports numpy, numba and ``xcsf`` and runs a 1,000-iteration fit on N = 100 (so
   the compiled kernels are loaded), nothing more: the interpreter, the libraries and the machine
   code;
2. ``data``: the baseline plus the benchmark's training data (``problems.make_data``: the inputs and
   targets of every iteration, and the 10,000 test samples);
3. ``run``: the data plus ``XCSF(n_max=N).fit`` over ``--iterations`` samples (each presented once,
   as in ``throughput.py``) and one ``predict`` on the test set.

``run - data`` is then what learning itself adds (population arrays, work buffers, the per-sample
training errors, the sample order); the population's own arrays are reported too (``nbytes``).
Writes a JSON (``--out``) and prints a table.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
for _p in (ROOT, HERE):
    if _p not in sys.path:
        sys.path.insert(0, _p)

DEFAULT_OUT = os.path.join(ROOT, "docs", "benchmarks", "memory.json")
STAGES = ("baseline", "data", "run")


def child(stage: str, problem: str, n_max: int, iterations: int, seed: int) -> None:
    import numpy as np
    import problems

    from xcsf import XCSF

    x, y = np.random.default_rng(seed).random((1000, problems.dims(problem)[0])), None
    y = problems.target(problem, x)
    XCSF(n_max=100, eps0=0.01, random_state=seed).fit(x, y, n_iter=1000).predict(x[:10])
    out = {"stage": stage}
    if stage in ("data", "run"):
        x_tr, y_tr, x_te, y_te = problems.make_data(problem, iterations, seed)
        out["data_bytes"] = int(x_tr.nbytes + y_tr.nbytes + x_te.nbytes + y_te.nbytes)
    if stage == "run":
        model = XCSF(n_max=n_max, eps0=0.01, random_state=seed)
        c0, t0 = time.process_time(), time.perf_counter()
        model.fit(x_tr, y_tr, n_iter=iterations)
        out["train_seconds"] = time.perf_counter() - t0
        out["train_cpu_seconds"] = time.process_time() - c0
        out["test_mae"] = float(np.abs(model.predict(x_te) - y_te).mean())
        out["population_bytes"] = int(sum(a.nbytes for a in model.population_))
        out["macro_size"] = model.n_macro_
    print(json.dumps(out))


def measure(stage: str, a) -> dict:
    cmd = [sys.executable, os.path.abspath(__file__), "--child", stage, "--problem", a.problem,
           "--n-max", str(a.n_max), "--iterations", str(a.iterations), "--seed", str(a.seed)]
    env = dict(os.environ, OMP_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1", MKL_NUM_THREADS="1",
               NUMBA_NUM_THREADS="1")
    load = os.getloadavg()[0]
    proc = subprocess.Popen(cmd, cwd=ROOT, env=env, stdout=subprocess.PIPE, text=True)
    stdout = proc.stdout.read()
    _pid, status, usage = os.wait4(proc.pid, 0)
    proc.returncode = os.waitstatus_to_exitcode(status)
    if proc.returncode != 0:
        raise SystemExit(f"child {stage} failed with exit {proc.returncode}")
    row = json.loads(stdout.strip().splitlines()[-1])
    row.update(maxrss_mib=usage.ru_maxrss / 1024.0, child_user_s=usage.ru_utime,
               child_sys_s=usage.ru_stime, loadavg_before=round(load, 2))
    return row


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--iterations", type=int, default=500_000)
    ap.add_argument("--n-max", type=int, default=6400)
    ap.add_argument("--problem", default="sin2", choices=("sin2", "sin3", "lin5"))
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", default=DEFAULT_OUT)
    ap.add_argument("--child", choices=STAGES, help=argparse.SUPPRESS)
    a = ap.parse_args(argv)
    if a.child:
        child(a.child, a.problem, a.n_max, a.iterations, a.seed)
        return 0

    from _common import machine_meta, shown, write_json

    meta = machine_meta(sys.argv[1:] if argv is None else argv)
    meta.update(problem=a.problem, n_max=a.n_max, iterations=a.iterations, seed=a.seed,
                how="ru_maxrss of each child process (os.wait4), KiB -> MiB")
    rows = {}
    for stage in STAGES:
        print(f"{stage} ...", file=sys.stderr, flush=True)
        rows[stage] = measure(stage, a)
    run = rows["run"]
    summary = {
        "peak_rss_mib": run["maxrss_mib"],
        "baseline_rss_mib": rows["baseline"]["maxrss_mib"],
        "data_adds_mib": rows["data"]["maxrss_mib"] - rows["baseline"]["maxrss_mib"],
        "learning_adds_mib": run["maxrss_mib"] - rows["data"]["maxrss_mib"],
        "population_mib": run["population_bytes"] / 2 ** 20,
        "iters_per_cpu_sec": a.iterations / run["train_cpu_seconds"],
    }
    write_json(a.out, {"meta": meta, "stages": rows, "summary": summary})
    print(f"{a.problem}, N = {a.n_max}, {a.iterations:,} iterations, seed {a.seed} "
          f"(load average before: {run['loadavg_before']:.2f})")
    for stage in STAGES:
        print(f"  {stage:9s} peak RSS {rows[stage]['maxrss_mib']:8.1f} MiB")
    print(f"  training data {summary['data_adds_mib']:.1f} MiB, learning adds "
          f"{summary['learning_adds_mib']:.1f} MiB (population arrays {summary['population_mib']:.2f} MiB); "
          f"fit took {run['train_seconds']:.1f} s wall, {run['train_cpu_seconds']:.1f} s cpu; "
          f"test MAE {run['test_mae']:.4g}")
    print(f"wrote {shown(a.out)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
