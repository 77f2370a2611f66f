"""Peer side of the throughput benchmark: PyPI's ``xcsf`` (C library, 1.5.x).

Runs inside the peer venv (``benchmarks/setup_peer.sh`` creates it)::

    OMP_NUM_THREADS=1 benchmarks/.peer-venv/bin/python benchmarks/peer_xcsf.py \
        --problem sin2 --n-max 6400 --iterations 100000 --seed 0

Prints one JSON line.  Protocol (shared with ``ours_xcsf.py``, see
``problems.py``): ``iterations`` fresh samples drawn uniformly from
``[0, 1]^n`` are each presented exactly once, in order (``shuffle=False``,
``max_trials = iterations``), i.e. exactly ``iterations`` learning
iterations; only ``fit`` is inside the training timer.  The test error is
the mean absolute error over 10,000 further fresh samples (all outputs),
predicted without covering (an empty match set predicts 0).

The PyPI package is imported as ``xcsf``, which clashes with this project's
``xcsf/`` package, hence the separate venv and the ``sys.path`` scrub below.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time

_HERE = os.path.dirname(os.path.abspath(__file__))
_ROOT = os.path.dirname(_HERE)


def _scrub_sys_path() -> None:
    """Drop the repo root (and cwd if it is the repo root) so that
    ``import xcsf`` finds the PyPI package, not ``/work/main/xcsf``."""
    keep = []
    for p in sys.path:
        ap = os.path.abspath(p or os.getcwd())
        if ap == _ROOT:
            continue
        keep.append(p)
    sys.path[:] = keep
    if _HERE not in sys.path:
        sys.path.insert(0, _HERE)


_scrub_sys_path()


import problems

try:
    import xcsf  # PyPI's package
except ImportError as exc:  # pragma: no cover - environment problem
    sys.exit(f"peer_xcsf.py: cannot import PyPI xcsf ({exc}); run benchmarks/setup_peer.sh")
if not hasattr(xcsf, "XCS"):
    sys.exit(f"peer_xcsf.py: imported {getattr(xcsf, '__file__', xcsf)!r}, not PyPI xcsf; "
             "run with benchmarks/.peer-venv/bin/python")

IMPL = "xcsf-c (PyPI 1.5.x)"


def peer_params(n_in: int, n_out: int, n_max: int, iterations: int, seed: int,
                spread_min: float = 0.1, mutation: str = "sam") -> dict:
    """Parameters as close as the library allows to the reference XCSF.

    Library defaults we override are marked; see README.md for the mapping.
    """
    return {
        "x_dim": n_in,
        "y_dim": n_out,
        "n_actions": 1,                 # supervised regression: one "action"
        "omp_num_threads": 1,           # library default 8
        "random_state": int(seed),      # library default -1 (time seeded)
        "pop_init": False,              # library default True (random initial population!)
        "max_trials": int(iterations),  # fit() runs exactly this many trials
        "perf_trials": min(1000, int(iterations)),  # metrics epoch; no effect on learning
        "pop_size": int(n_max),         # N (micro-classifiers)
        "loss_func": "mae",             # classifier error = |y - p| averaged over outputs
        "set_subsumption": False,
        "theta_sub": 20,                # library default 100
        "e0": 0.01,
        "alpha": 1.0,                   # library default 0.1
        "nu": 5,
        "beta": 0.1,
        "delta": 0.1,
        "theta_del": 20,
        "init_fitness": 0.01,
        "init_error": 0.0,
        "m_probation": 2**31 - 1,       # library default 10000: deletes never-matching rules first; off
        "stateful": True,               # only affects DGP conditions
        "compaction": False,
        "ea": {
            "select_type": "tournament",  # library default roulette
            "select_size": 0.4,           # tau (per-copy tournament probability)
            "theta_ea": 50,
            "lambda": 2,
            "p_crossover": 0.8,           # library default
            "err_reduc": 1.0,             # library default: offspring error = parents' mean
            "fit_reduc": 0.1,             # library default: offspring fitness = 0.1 * parents'
            "subsumption": True,          # EA subsumption on (library default off)
            "pred_reset": False,          # offspring inherit the parent's RLS weights
        },
        "condition": {
            "type": "hyperellipsoid",     # axis-parallel, no rotation
            "args": {
                "eta": 0.0,               # no centre drift towards inputs
                "min": 0.0,
                "max": 1.0,
                # covering: centre = x, radius_i ~ U[spread_min, max - min] = U[0.1, 1]
                "spread_min": float(spread_min),
                "p_mu": 0.04,             # used only when sam is False
                "mu": 0.1,                # used only when sam is False
                "sam": mutation == "sam",  # library default True (self-adaptive rates)
            },
        },
        "prediction": {
            "type": "rls_linear",
            "args": {"x0": 1.0, "scale_factor": 1000.0, "lambda": 1.0},
        },
    }


def _compare(got, wanted, path):
    """The C side ignores or clamps some values with only a printf; verify
    that get_params() reports exactly what we asked for."""
    if isinstance(wanted, dict):
        for k, v in wanted.items():
            if k not in got:
                # get_params() omits select_size unless tournament etc.
                raise SystemExit(f"peer_xcsf.py: parameter {path}{k} not reported by xcsf")
            _compare(got[k], v, f"{path}{k}.")
    elif isinstance(wanted, float) or isinstance(got, float):
        if abs(float(got) - float(wanted)) > 1e-12 * max(1.0, abs(float(wanted))):
            raise SystemExit(f"peer_xcsf.py: parameter {path[:-1]} is {got!r}, wanted {wanted!r}")
    elif got != wanted:
        raise SystemExit(f"peer_xcsf.py: parameter {path[:-1]} is {got!r}, wanted {wanted!r}")


def run(problem: str, n_max: int, iterations: int, seed: int, spread_min: float,
        mutation: str, show_params: bool) -> dict:
    x_tr, y_tr, x_te, y_te = problems.make_data(problem, iterations, seed)
    n_in, n_out = problems.dims(problem)
    params = peer_params(n_in, n_out, n_max, iterations, seed, spread_min, mutation)
    model = xcsf.XCS(**params)
    _compare(model.get_params(), params, "")
    if show_params:
        print(json.dumps(model.get_params(), indent=1), file=sys.stderr)

    c0, t0 = time.process_time(), time.perf_counter()
    model.fit(x_tr, y_tr, shuffle=False, warm_start=False, verbose=False)
    train_s = time.perf_counter() - t0
    train_cpu = time.process_time() - c0  # robust to other load on the machine
    mset_size = float(model.mset_size())  # moving average (beta) at end of training
    if model.time() != iterations:  # EA clock = number of learning trials
        raise SystemExit(f"peer_xcsf.py: ran {model.time()} trials, wanted {iterations}")

    t0 = time.perf_counter()
    pred = model.predict(x_te)
    pred_s = time.perf_counter() - t0

    return {
        **problems.run_row(IMPL, problem, n_max, iterations, seed, train_s, train_cpu, pred, y_te, pred_s),
        "macro_size": int(model.pset_size()),
        "micro_size": int(model.pset_num()),
        "mset_size": round(mset_size, 1),
        "version": str(model.get_params().get("version")),
        "omp_num_threads_env": os.environ.get("OMP_NUM_THREADS"),
    }


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    problems.add_run_arguments(ap)
    ap.add_argument("--spread-min", type=float, default=0.1,
                    help="smallest covering radius (radius ~ U[spread_min, 1])")
    ap.add_argument("--mutation", choices=["sam", "fixed"], default="sam",
                    help="sam: library default self-adaptive rates; fixed: p_mu=0.04, sigma=0.1")
    ap.add_argument("--show-params", action="store_true",
                    help="print xcsf.get_params() to stderr")
    a = ap.parse_args(argv)
    problems.check_run_arguments(ap, a)
    row = run(a.problem, a.n_max, a.iterations, a.seed, a.spread_min, a.mutation, a.show_params)
    print(json.dumps(row), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
