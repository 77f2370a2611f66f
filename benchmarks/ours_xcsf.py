"""Our side of the throughput benchmark: this project's ``xcsf`` package.

Runs in the project venv, same CLI and JSON line as ``peer_xcsf.py``::

    OMP_NUM_THREADS=1 .venv/bin/python benchmarks/ours_xcsf.py \
        --problem sin2 --n-max 6400 --iterations 100000 --seed 0

Same protocol (see ``problems.py``): the ``iterations`` fresh training
samples are passed as ``X`` ``(iterations, n)`` / ``y`` ``(iterations, m)``
with ``n_iter=iterations``, so each is presented once, in order.  Before the
timed run an untimed warm-up fit on a separate small model triggers any JIT
compilation (numba), so ``train_seconds`` measures learning only; its cost
is reported as ``warmup_seconds``.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time

_HERE = os.path.dirname(os.path.abspath(__file__))
_ROOT = os.path.dirname(_HERE)
if _HERE not in sys.path:
    sys.path.insert(0, _HERE)
if _ROOT not in sys.path:
    sys.path.insert(1, _ROOT)  # our package lives at <repo>/xcsf

import numpy as np
import problems

from xcsf import XCSF  # ours, not PyPI's

IMPL = "ours"


def run(problem: str, n_max: int, iterations: int, seed: int, warmup: int) -> dict:
    x_tr, y_tr, x_te, y_te = problems.make_data(problem, iterations, seed)

    warm_s = 0.0
    if warmup > 0:  # untimed: compile the learning and prediction paths
        k = min(warmup, iterations)
        t0 = time.perf_counter()
        w = XCSF(n_max=min(n_max, 100), eps0=0.01, random_state=seed)
        w.fit(x_tr[:k], y_tr[:k], n_iter=k)
        w.predict(x_te[:10])
        warm_s = time.perf_counter() - t0

    model = XCSF(n_max=n_max, eps0=0.01, random_state=seed)
    c0, t0 = time.process_time(), time.perf_counter()
    model.fit(x_tr, y_tr, n_iter=iterations)
    train_s = time.perf_counter() - t0
    train_cpu = time.process_time() - c0  # robust to other load on the machine

    t0 = time.perf_counter()
    pred = np.asarray(model.predict(x_te), dtype=float)
    pred_s = time.perf_counter() - t0

    return {
        **problems.run_row(IMPL, problem, n_max, iterations, seed, train_s, train_cpu, pred, y_te, pred_s),
        "macro_size": int(model.n_macro_),
        "micro_size": int(model.n_micro_),
        "warmup_seconds": round(warm_s, 3),
        "omp_num_threads_env": os.environ.get("OMP_NUM_THREADS"),
    }


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    problems.add_run_arguments(ap)
    ap.add_argument("--warmup", type=int, default=1000,
                    help="iterations of the untimed JIT warm-up fit (0: none)")
    a = ap.parse_args(argv)
    problems.check_run_arguments(ap, a)
    print(json.dumps(run(a.problem, a.n_max, a.iterations, a.seed, a.warmup)), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
