"""Memory and time of the tasks' big files: ``xcsf-arm reach`` on 20,000 and 100,000 tests with
their trajectories, and reading a tests file of 200 MB (issue 26, item 5).

Run with the project venv::

    .venv/bin/python benchmarks/big_files.py [--tree PATH] [--sizes 20000 100000] [--mb 200]
        [--work DIR] [--before FILE.json] [--out docs/benchmarks/big_files.json]

Each case runs in a fresh child process of the tree's own venv (``PATH/.venv/bin/python`` where
there is one), with ``PYTHONPATH=PATH``; the parent reads its peak resident set (``ru_maxrss`` from
``os.wait4``) and its wall time. The cases:

- ``reach N``: ``xcsf-arm reach --model M --method pinv --tests T --out R --no-progress`` on N random
  tests (``random_tests(N, 0.1, default_rng(0))``, the planar arm), the trajectories kept, the
  model trained by the tree itself (``xcsf-arm train --iterations 20000 --seed 0``, not timed);
- ``reach 78``: the same on the paper's 78 suite tests, the floor of a ``reach`` process (the
  imported libraries and compiled kernels);
- ``load 200 MB``: ``tasks.reaching.load_tests`` of a tests file of about ``--mb`` MB (the 100,000
  tests' file repeated, in ``save_tests``' layout), parse and validation.

The SHA-256 of each results file's summary and records, the wall time masked (``results_digest``),
shows whether two trees wrote the same results.

The files are made once in ``--work`` (default: a temporary folder) and kept there for another
tree's run. ``--tree`` measures another checkout, e.g. the commit before a change; ``--before``
prints its JSON beside this run's. A model file with a 3 GiB member and ``fit`` at 200, 500 and
1000 input columns are measured by ``big_member.py`` and ``wide_inputs.py``
(``docs/benchmarks/big_member.json``, ``wide_inputs.json``).
"""
from __future__ import annotations

import argparse
import hashlib
import json
import os
import re
import signal
import subprocess
import sys
import tempfile
import time

os.environ.setdefault("MUJOCO_GL", "disable")
HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
sys.path.insert(0, ROOT)
DEFAULT_OUT = os.path.join(ROOT, "docs", "benchmarks", "big_files.json")
ITERATIONS = 20_000

LOAD = """
import sys, time
from tasks import reaching
t0 = time.perf_counter()
tests = reaching.load_tests(sys.argv[1])
print(f"{len(tests)} tests in {time.perf_counter() - t0:.1f} s")
"""


def python_of(tree: str) -> str:
    venv = os.path.join(tree, ".venv", "bin", "python")
    return venv if os.path.exists(venv) else sys.executable


def child(tree: str, args: list[str]) -> dict:
    """Runs ``python args`` of ``tree`` in a child; its wall time, peak RSS, exit and last line."""
    env = {**os.environ, "PYTHONPATH": tree, "MUJOCO_GL": "disable"}
    t0 = time.perf_counter()
    proc = subprocess.Popen([python_of(tree), *args], cwd=tree, env=env, stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True)
    out = proc.stdout.read().strip()
    _, status, usage = os.wait4(proc.pid, 0)
    row = {"seconds": round(time.perf_counter() - t0, 1), "max_rss_mb": round(usage.ru_maxrss / 1024, 1),
           "exit": os.waitstatus_to_exitcode(status), "said": out.splitlines()[-1][:300] if out else ""}
    if os.WIFSIGNALED(status):
        row["said"] = f"killed by {signal.Signals(os.WTERMSIG(status)).name}"
    return row


def results_digest(path: str) -> str:
    """SHA-256 of a results file's summary and records, the wall time masked (the rest is seeded; the
    ``meta`` before them names the tree's files and what it records of the arm)."""
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        head = fh.read(1 << 20)
        head = head[head.index(b', "summary": '):]
        h.update(re.sub(rb'"wall_time_s": [0-9.e+-]+', b"T", head, count=1))
        for piece in iter(lambda: fh.read(1 << 24), b""):
            h.update(piece)
    return h.hexdigest()[:16]


def make_files(work: str, sizes: list[int], mb: float) -> dict:
    """The tests files (made once, kept in ``work``): one per size and the big one."""
    import numpy as np

    from tasks import reaching

    files = {}
    for n in sorted(set(sizes) | {100_000}):
        path = os.path.join(work, f"tests-{n}.json")
        if not os.path.exists(path):
            reaching.save_tests(reaching.random_tests(n, 0.1, np.random.default_rng(0)), path)
        files[n] = path
    big = os.path.join(work, f"tests-{mb:g}MB.json")
    if not os.path.exists(big):
        body = open(files[100_000]).read().strip()[1:-1].strip()   # the entries of the 100,000 tests
        copies = max(1, round(mb * 1e6 / len(body)))
        with open(big + ".part", "w") as fh:
            fh.write("[\n" + ",\n".join([body] * copies) + "\n]\n")
        os.replace(big + ".part", big)
    files["big"] = big
    return files


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--tree", default=ROOT)
    ap.add_argument("--sizes", type=int, nargs="+", default=[20_000, 100_000])
    ap.add_argument("--mb", type=float, default=200.0)
    ap.add_argument("--work", default=None, help="folder for the tests files (kept; default: a temporary one)")
    ap.add_argument("--before", default=None, help="another tree's JSON of this benchmark, shown beside")
    ap.add_argument("--out", default=DEFAULT_OUT)
    a = ap.parse_args()
    tree = os.path.abspath(a.tree)
    temporary = None
    if a.work is None:
        temporary = tempfile.TemporaryDirectory()
        work = temporary.name
    else:
        work = os.path.abspath(a.work)
        os.makedirs(work, exist_ok=True)
    files = make_files(work, a.sizes, a.mb)
    git = subprocess.run(["git", "-C", tree, "rev-parse", "--short", "HEAD"], capture_output=True, text=True)
    model = os.path.join(work, f"model-{git.stdout.strip() or 'tree'}.npz")
    if not os.path.exists(model):
        made = child(tree, ["-m", "tasks.cli.main", "train", "--iterations", str(ITERATIONS), "--seed", "0",
                            "--no-progress", "--out", model])
        if made["exit"] != 0:
            sys.exit(f"training the model failed: {made['said']}")
    cases = {}
    for n in [78] + a.sizes:
        out = os.path.join(work, f"results-{n}.json")
        tests = [] if n == 78 else ["--tests", files[n]]
        row = child(tree, ["-m", "tasks.cli.main", "reach", "--model", model, "--method", "pinv", *tests,
                           "--out", out, "--no-progress"])
        row["tests_mb"] = round(os.path.getsize(files[n]) / 1e6, 1) if n != 78 else 0.0
        if os.path.exists(out):
            row["results_mb"] = round(os.path.getsize(out) / 1e6, 1)
            row["results_digest"] = results_digest(out)
            os.remove(out)
        cases[f"reach {n}"] = row
        print(f"reach {n}: {row}", flush=True)
    row = child(tree, ["-c", LOAD, files["big"]])
    row["tests_mb"] = round(os.path.getsize(files["big"]) / 1e6, 1)
    cases[f"load {a.mb:g} MB"] = row
    print(f"load {a.mb:g} MB: {row}", flush=True)
    result = {"tree": tree, "commit": git.stdout.strip(), "model_iterations": ITERATIONS, "method": "pinv",
              "cases": cases}
    with open(a.out, "w") as fh:
        json.dump(result, fh, indent=1)
        fh.write("\n")
    before = json.load(open(a.before))["cases"] if a.before else {}
    print()
    head = f"{'case':<16} {'file MB':>8} {'results MB':>10} " + (f"{'before s':>9} {'before MB':>10} " if before
                                                                   else "") + f"{'s':>7} {'peak MB':>8}  results"
    print(head)
    for name, r in cases.items():
        b = before.get(name)
        was = f"{b['seconds']:>9} {b['max_rss_mb']:>10} " if b else (" " * 21 if before else "")
        same = "" if not (b and "results_digest" in r) else (
            "  as before" if b.get("results_digest") == r["results_digest"] else "  DIFFER from before")
        print(f"{name:<16} {r['tests_mb']:>8} {str(r.get('results_mb', '-')):>10} {was}{r['seconds']:>7} "
              f"{r['max_rss_mb']:>8}  {r.get('results_digest', '')}{same}")
    if temporary is not None:
        temporary.cleanup()


if __name__ == "__main__":
    main()
