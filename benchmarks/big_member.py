"""Memory and time before a model file with a huge member is refused.

Run with the project venv::

    .venv/bin/python benchmarks/big_member.py [--gib 3] [--tree PATH] [--out docs/benchmarks/big_member.json]

Builds (in a temporary folder) a small saved model with one member replaced by ``--gib`` GiB of
zeros, deflated: a file of a few MB whose directory and ``.npy`` header declare the full size
(written in chunks, so building it needs no such memory). Two variants: the member replaces
``pop_gain`` (a known name of the wrong shape), or is added under an unknown name. Each load runs in
a fresh child process (``XCSF.load``); the parent reads its peak resident set (``ru_maxrss`` from
``os.wait4``), its wall time, and how it ended (the refusal's first words). ``--tree`` loads with
another checkout (``PYTHONPATH``), e.g. the commit before a change.
"""
from __future__ import annotations

import argparse
import json
import os
import signal
import subprocess
import sys
import tempfile
import time
import zipfile

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
sys.path.insert(0, ROOT)
DEFAULT_OUT = os.path.join(ROOT, "docs", "benchmarks", "big_member.json")

CHILD = """
import sys
from xcsf import XCSF
try:
    XCSF.load(sys.argv[1])
    print("loaded")
except Exception as exc:
    print(f"{type(exc).__name__}: {exc}"[:300])
"""


def build(folder: str, gib: float, member: str) -> str:
    """A saved small model with ``member`` (a .npy name) holding ``gib`` GiB of zeros, deflated."""
    from xcsf import XCSF
    rng = np.random.default_rng(0)
    x = rng.random((300, 2))
    good = os.path.join(folder, "good.npz")
    XCSF(n_max=40, random_state=0).fit(x, np.sin(3 * x.sum(1)), n_iter=500).save(good)
    path = os.path.join(folder, f"big-{member}.npz")
    n = int(gib * 2 ** 30) // 8
    chunk = np.zeros(2 ** 20).tobytes()
    with zipfile.ZipFile(good) as z, zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as out:
        for info in z.infolist():
            if info.filename != member:
                out.writestr(info.filename, z.read(info))
        with out.open(member, "w", force_zip64=True) as fh:
            np.lib.format.write_array_header_1_0(fh, {"descr": "<f8", "fortran_order": False, "shape": (n,)})
            left = n * 8
            while left:
                step = min(left, len(chunk))
                fh.write(chunk[:step])
                left -= step
    return path


def load(path: str, tree: str) -> dict:
    env = {**os.environ, "PYTHONPATH": tree, "MUJOCO_GL": "disable"}
    t0 = time.perf_counter()
    proc = subprocess.Popen([sys.executable, "-c", CHILD, path], cwd=tree, env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
    out = proc.stdout.read().strip()
    _, status, usage = os.wait4(proc.pid, 0)
    row = {"seconds": round(time.perf_counter() - t0, 2), "max_rss_mb": round(usage.ru_maxrss / 1024, 1),
           "file_mb": round(os.path.getsize(path) / 2 ** 20, 1), "outcome": out}
    if os.WIFSIGNALED(status):
        row["outcome"] = f"killed by {signal.Signals(os.WTERMSIG(status)).name}"
    return row


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--gib", type=float, default=3.0)
    ap.add_argument("--tree", default=ROOT)
    ap.add_argument("--out", default=DEFAULT_OUT)
    a = ap.parse_args()
    tree = os.path.abspath(a.tree)
    rows = {}
    with tempfile.TemporaryDirectory() as tmp:
        for member in ("pop_gain.npy", "junk.npy"):
            path = build(tmp, a.gib, member)
            rows[member] = load(path, tree)
            r = rows[member]
            print(f"{member:>14}: {r['file_mb']} MB file, {r['seconds']} s, peak {r['max_rss_mb']:.0f} MB: "
                  f"{r['outcome'][:150]}", flush=True)
            os.remove(path)
    with open(a.out, "w") as fh:
        json.dump({"tree": tree, "gib": a.gib, "members": rows}, fh, indent=1)
        fh.write("\n")


if __name__ == "__main__":
    main()
