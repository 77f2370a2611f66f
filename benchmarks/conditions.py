"""What rotation buys: rotating hyperellipsoids vs axis-parallel ellipsoids vs intervals.

Same XCSF, same budget, same seeds; only ``condition`` differs. Problems: the paper's f2 with
n = 3, m = 1 (oblique context structure: sum of x_i), and classic sin(2 pi (x1 + x2)) (oblique
too). Prints mean absolute test error and macro-population size per condition kind and writes
``docs/benchmarks/conditions.json`` (``--out``).

    .venv/bin/python benchmarks/conditions.py [--iterations 100000] [--n-max 1600] [--seeds 2] [--out FILE]
"""
import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from tasks.experiments.functions import sample
from xcsf import XCSF

KINDS = ("ellipsoid", "axis_ellipsoid", "interval")


def f2_problem(n, rng):
    return sample("f2", n, 3, 1, 1.0, 1.0, rng)          # context, prediction input, target


def sine_problem(n, rng):
    x = rng.random((n, 2))
    return None, x, np.sin(2 * np.pi * (x[:, 0] + x[:, 1]))


PROBLEMS = {"f2 (n=3, m=1)": f2_problem, "sin(2pi(x1+x2))": sine_problem}


def run(problem, kind, seed, iterations, n_max):
    rng = np.random.default_rng([seed, 0])
    c, x, y = PROBLEMS[problem](iterations, rng)
    ct, xt, yt = PROBLEMS[problem](5000, np.random.default_rng([seed, 1]))
    model = XCSF(n_max=n_max, condition=kind, random_state=seed)
    start = time.perf_counter()
    model.fit(x, y, context=c)
    seconds = time.perf_counter() - start
    pred = model.predict(xt, context=ct).reshape(len(xt), -1)
    err = float(np.abs(pred - np.reshape(yt, (len(xt), -1))).mean())
    return {"problem": problem, "condition": kind, "seed": seed, "test_mae": err,
            "macro": model.n_macro_, "seconds": seconds}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--iterations", type=int, default=100_000)
    ap.add_argument("--n-max", type=int, default=1600)
    ap.add_argument("--seeds", type=int, default=2)
    ap.add_argument("--out", default=str(ROOT / "docs" / "benchmarks" / "conditions.json"))
    a = ap.parse_args(argv)
    XCSF(n_max=20, random_state=0).fit(np.random.rand(50, 2), np.random.rand(50))   # compile
    rows = [run(p, k, s, a.iterations, a.n_max) for p in PROBLEMS for k in KINDS for s in range(a.seeds)]
    print(f"{'problem':<18} {'condition':<15} {'test MAE':>10} {'macro':>7}   ({a.iterations} iterations, "
          f"N={a.n_max}, {a.seeds} seeds)")
    table = []
    for p in PROBLEMS:
        for k in KINDS:
            sel = [r for r in rows if r["problem"] == p and r["condition"] == k]
            mae, macro = np.mean([r["test_mae"] for r in sel]), np.mean([r["macro"] for r in sel])
            table.append({"problem": p, "condition": k, "test_mae": mae, "macro": macro})
            print(f"{p:<18} {k:<15} {mae:>10.5f} {macro:>7.0f}")
    out = Path(a.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps({"args": vars(a), "summary": table, "runs": rows}, indent=1))
    print(f"written: {out}")


if __name__ == "__main__":
    main()
