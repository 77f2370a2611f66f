"""Cold and warm start: seconds from the command to the first training iteration.

Each command runs in a fresh process twice with ``NUMBA_CACHE_DIR`` set to a new, empty folder:
the first run compiles the kernels for its ``k`` and ``p`` (cold, as on a fresh clone), the
second loads them from that cache (warm).

* ``fit2d``: ``XCSF().fit`` of 3,000 samples of a 2-D function, stopped after its first
  iteration (``n_iter=1``): the process's whole life is import, data, compilation, one iteration.
* ``fit2d-compact``: the same with compaction from iteration 2,000 of 3,000 and one prediction:
  every kernel a Figure 2 run needs (learning, the switch, compacting, prediction).
* ``arm``: ``python -m tasks.cli.main train --iterations 2000 --out <tmp>/m.npz`` as a user runs it
  (``xcsf-arm train``); its time includes the 2,000 iterations, the prediction error on 5,000
  fresh samples (which compiles the prediction kernel) and writing the model, so it is an upper
  bound of the time to the first iteration.

Each row also counts numba's compilations in that process (``compilations``; 0 when all came from
the cache) and names the functions compiled for more than one signature (``repeated``): a second
signature of a kernel is a second full compilation, usually from an argument typed as a literal.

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
FIT2D_COMPACT = FIT2D.replace("XCSF(n_max=400, random_state=0).fit(x, y, n_iter=1)",
                              "XCSF(n_max=400, random_state=0, compaction_iteration=2000)"
                              ".fit(x, y, n_iter=3000).predict(x[:1])")
ARM = ("import runpy, sys\n"
       "sys.argv = ['xcsf-arm', 'train', '--iterations', '2000', '--out', sys.argv[1]]\n"
       "runpy.run_module('tasks.cli.main', run_name='__main__')\n")
#: Run first in every measured process: counts numba's compilations per function and writes them
#: as JSON to the file named by the first argument after ``-c``'s script (then drops it).
COUNT_COMPILES = (
    "import atexit, collections, json, sys\n"
    "from numba.core import event\n"
    "_counts, _out = collections.Counter(), sys.argv.pop(1)\n"
    "class _Count(event.Listener):\n"
    "    def on_start(self, e): _counts[e.data['dispatcher'].py_func.__qualname__] += 1\n"
    "    def on_end(self, e): pass\n"
    "event.register('numba:compile', _Count())\n"
    "atexit.register(lambda: open(_out, 'w').write(json.dumps(_counts)))\n")


def timed(script, args, env, tmp):
    """Runs ``script`` (after ``COUNT_COMPILES``) in a fresh interpreter: its wall and CPU seconds
    and numba's compilations in it."""
    counts_file = os.path.join(tmp, "compiles.json")
    load = os.getloadavg()[0]
    t, c = time.perf_counter(), os.times()
    subprocess.run([sys.executable, "-c", COUNT_COMPILES + script, counts_file, *args], cwd=ROOT,
                   env=env, check=True, capture_output=True, timeout=900)
    c2 = os.times()
    with open(counts_file) as f:
        counts = json.load(f)
    return {"wall_s": round(time.perf_counter() - t, 2),
            "cpu_s": round(c2.children_user + c2.children_system - c.children_user - c.children_system, 2),
            "loadavg_before": round(load, 2), "compilations": sum(counts.values()),
            "functions": len(counts), "repeated": {k: v for k, v in sorted(counts.items()) if v > 1}}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=1)
    ap.add_argument("--out", default=os.path.join(ROOT, "docs", "benchmarks", "cold_start.json"))
    a = ap.parse_args(argv)
    rows = []
    for rep in range(a.repeats):
        for name, script in (("fit2d", FIT2D), ("fit2d-compact", FIT2D_COMPACT), ("arm", ARM)):
            with tempfile.TemporaryDirectory() as tmp:
                env = dict(os.environ, NUMBA_CACHE_DIR=os.path.join(tmp, "numba"),
                           PYTHONPATH=ROOT, MUJOCO_GL="disable")
                args = [os.path.join(tmp, "m.npz")] if name == "arm" else []
                for start in ("cold", "warm"):
                    r = {"command": name, "start": start, "repeat": rep, **timed(script, args, env, tmp)}
                    rows.append(r)
                    print(f"{name:13} {start:5} {r['wall_s']:6.1f} s wall {r['cpu_s']:6.1f} s cpu "
                          f"{r['compilations']:3d} compilations of {r['functions']:2d} functions "
                          f"(load {r['loadavg_before']}){' repeated: ' + str(r['repeated']) if r['repeated'] else ''}",
                          flush=True)
    os.makedirs(os.path.dirname(a.out), exist_ok=True)
    with open(a.out, "w") as f:
        json.dump({"cpu_count": os.cpu_count(), "rows": rows}, f, indent=1)
        f.write("\n")


if __name__ == "__main__":
    main()
