"""Cold and warm start: seconds from the command to the first training iteration.

Each command runs in a fresh process twice with ``NUMBA_CACHE_DIR`` set to a new, empty folder:
the first run compiles the kernels for its ``k`` and ``p`` (cold, as on a fresh clone), the
second loads them from that cache (warm).

* ``fit2d``: ``XCSF().fit`` of 3,000 samples of a 2-D function, stopped after its first
  iteration (``n_iter=1``): the process's whole life is import, data, compilation, one iteration.
* ``arm``: ``python -m tasks.cli.main train --iterations 2000 --out <tmp>/m.npz`` as a user runs it
  (``xcsf-arm train``); its time includes the 2,000 iterations, the prediction error on 5,000
  fresh samples (which compiles the prediction kernel) and writing the model, so it is an upper
  bound of the time to the first iteration.

Prints the table and writes ``docs/benchmarks/cold_start.json`` (``--out``)::

    .venv/bin/python benchmarks/cold_start.py [--repeats 1] [--out docs/benchmarks/cold_start.json]
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)

FIT2D = (
    "import numpy as np\n"
    "from xcsf import XCSF\n"
    "x = np.random.default_rng(0).random((3000, 2))\n"
    "y = np.sin(2 * np.pi * x.sum(1))\n"
    "XCSF(n_max=400, random_state=0).fit(x, y, n_iter=1)\n")


def timed(cmd, env):
    load = os.getloadavg()[0]
    t, c = time.perf_counter(), os.times()
    subprocess.run(cmd, cwd=ROOT, env=env, check=True, capture_output=True, timeout=900)
    c2 = os.times()
    return {"wall_s": round(time.perf_counter() - t, 2),
            "cpu_s": round(c2.children_user + c2.children_system - c.children_user - c.children_system, 2),
            "loadavg_before": round(load, 2)}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=1)
    ap.add_argument("--out", default=os.path.join(ROOT, "docs", "benchmarks", "cold_start.json"))
    a = ap.parse_args(argv)
    rows = []
    for rep in range(a.repeats):
        for name in ("fit2d", "arm"):
            with tempfile.TemporaryDirectory() as tmp:
                env = dict(os.environ, NUMBA_CACHE_DIR=os.path.join(tmp, "numba"),
                           PYTHONPATH=ROOT, MUJOCO_GL="disable")
                cmd = ([sys.executable, "-c", FIT2D] if name == "fit2d" else
                       [sys.executable, "-m", "tasks.cli.main", "train", "--iterations", "2000",
                        "--out", os.path.join(tmp, "m.npz")])
                for start in ("cold", "warm"):
                    r = {"command": name, "start": start, "repeat": rep, **timed(cmd, env)}
                    rows.append(r)
                    print(f"{name:6} {start:5} {r['wall_s']:6.1f} s wall {r['cpu_s']:6.1f} s cpu "
                          f"(load {r['loadavg_before']})", flush=True)
    os.makedirs(os.path.dirname(a.out), exist_ok=True)
    with open(a.out, "w") as f:
        json.dump({"cpu_count": os.cpu_count(), "rows": rows}, f, indent=1)
        f.write("\n")


if __name__ == "__main__":
    main()
