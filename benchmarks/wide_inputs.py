"""``fit`` at 200, 500 and 1000 input columns: time per iteration, memory, or the refusal.

Run with the project venv::

    .venv/bin/python benchmarks/wide_inputs.py [--widths 200 500 1000] [--iterations 50]
        [--tree PATH] [--out docs/benchmarks/wide_inputs.json]

Each case is a fresh child process (so a crash is a result, not the end of the benchmark); the
parent reads its peak resident set (``ru_maxrss`` from ``os.wait4``) and its exit status. Per width:

* classic XCSF (conditions and predictions on all ``d`` columns: rotating ellipsoids in ``d``
  dimensions, ``d(d-1)/2`` angles per classifier), and separated inputs (a 2-column context,
  predictions linear in the ``d`` columns), each with ``n_max=20`` on 50 rows of uniform inputs,
  targets their sum: a first ``fit`` of ``--iterations`` (compiling or loading the kernels), then
  the same ``fit`` again, timed: seconds per iteration;
* classic XCSF with the default ``n_max=6400``: refused before anything is allocated if the
  population would not fit in this machine's memory (``xcsf._validation.check_population_size``),
  else one iteration is timed.

``--tree`` runs the children on another checkout (``PYTHONPATH``), e.g. the commit before a
change, for a before/after table. Writes a JSON (``--out``) and prints a table.
"""
from __future__ import annotations

import argparse
import json
import os
import signal
import subprocess
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
DEFAULT_OUT = os.path.join(ROOT, "docs", "benchmarks", "wide_inputs.json")

CHILD = """
import json, sys, time, numpy as np
from xcsf import XCSF
d, mode, n_max, iterations = int(sys.argv[1]), sys.argv[2], int(sys.argv[3]), int(sys.argv[4])
X = np.random.default_rng(0).random((50, d))
kw = {"context": X[:, :2]} if mode == "separated" else {}
def fit():
    return XCSF(n_max=n_max, random_state=0).fit(X, X.sum(1), n_iter=iterations, **kw)
out = {}
try:
    t = time.perf_counter(); fit(); out["first_s"] = time.perf_counter() - t
    c = time.process_time(); m = fit(); out["cpu_s_per_iteration"] = (time.process_time() - c) / iterations
    out["finite"] = bool(np.all(np.isfinite(m.predict(X, **kw))))
except ValueError as exc:
    out["refused"] = str(exc)
print(json.dumps(out))
"""


def run_case(d: int, mode: str, n_max: int, iterations: int, tree: str) -> dict:
    env = {**os.environ, "PYTHONPATH": tree, "MUJOCO_GL": "disable"}
    proc = subprocess.Popen([sys.executable, "-c", CHILD, str(d), mode, str(n_max), str(iterations)],
                            cwd=tree, env=env, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
    out = proc.stdout.read()
    _, status, usage = os.wait4(proc.pid, 0)
    row = {"columns": d, "mode": mode, "n_max": n_max, "iterations": iterations,
           "max_rss_mb": round(usage.ru_maxrss / 1024, 1)}
    if os.WIFSIGNALED(status):
        row["crash"] = signal.Signals(os.WTERMSIG(status)).name
    elif out.strip():
        row.update(json.loads(out.strip().splitlines()[-1]))
    else:
        row["exit"] = os.WEXITSTATUS(status)
    return row


def describe(row: dict) -> str:
    if "crash" in row:
        return f"crash ({row['crash']})"
    if "refused" in row:
        return "refused: " + row["refused"].split(":")[0]
    if "cpu_s_per_iteration" in row:
        return f"{row['cpu_s_per_iteration'] * 1e3:.2f} ms/iteration (first fit {row['first_s']:.1f} s)"
    return f"exit {row.get('exit')}"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--widths", type=int, nargs="+", default=[200, 500, 1000])
    ap.add_argument("--iterations", type=int, default=50)
    ap.add_argument("--tree", default=ROOT)
    ap.add_argument("--out", default=DEFAULT_OUT)
    a = ap.parse_args()
    rows = []
    print(f"{'columns':>8} {'mode':>10} {'n_max':>6} {'peak MB':>8}  result")
    for d in a.widths:
        for mode, n_max in (("classic", 20), ("separated", 20), ("classic", 6400)):
            row = run_case(d, mode, n_max, a.iterations if n_max == 20 else 1, os.path.abspath(a.tree))
            rows.append(row)
            print(f"{d:>8} {mode:>10} {n_max:>6} {row['max_rss_mb']:>8.0f}  {describe(row)}", flush=True)
    with open(a.out, "w") as fh:
        json.dump({"tree": os.path.abspath(a.tree), "rows": rows}, fh, indent=1)
        fh.write("\n")


if __name__ == "__main__":
    main()
