"""A tests file of N random tests (default 100,000) through `xcsf-arm reach`: validation time of
the file, suite time, peak memory (issue 15, item 5).

    python benchmarks/bench_big_tests_file.py [N] [--method pinv] [--iterations 30000]

Trains a forward model (seed 0) once, writes the tests file, then runs `xcsf-arm reach
--no-trajectories` in a child process and reports its peak RSS (ru_maxrss of the child).
"""
from __future__ import annotations

import argparse
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "disable")
ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import numpy as np

from tasks import reaching
from tasks.training import train_arm_model


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("n", type=int, nargs="?", default=100_000)
    ap.add_argument("--method", default="pinv")
    ap.add_argument("--iterations", type=int, default=30_000)
    ap.add_argument("--trajectories", action="store_true", help="keep trajectories in the JSON")
    a = ap.parse_args()
    work = Path(tempfile.mkdtemp(prefix="bigtests."))
    tests_file, model_file, out = work / "tests.json", work / "model.npz", work / "results.json"
    reaching.save_tests(reaching.random_tests(a.n, 0.1, np.random.default_rng(0)), tests_file)
    t0 = time.perf_counter()
    reaching.load_tests(tests_file)
    validate = time.perf_counter() - t0
    print(f"{a.n} tests: file {tests_file.stat().st_size / 1e6:.1f} MB, validation {validate:.2f} s")
    train_arm_model(a.iterations, seed=0).save(model_file)
    cmd = [sys.executable, "-m", "tasks.cli.main", "reach", "--model", str(model_file), "--method", a.method,
           "--tests", str(tests_file), "--out", str(out), "--no-progress"]
    if not a.trajectories:
        cmd.append("--no-trajectories")
    t0 = time.perf_counter()
    p = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True,
                       env={**os.environ, "PYTHONPATH": str(ROOT)})
    wall = time.perf_counter() - t0
    peak_mb = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024
    print(p.stdout.strip().splitlines()[-2] if p.returncode == 0 else p.stderr)
    print(f"reach --method {a.method}{'' if a.trajectories else ' --no-trajectories'}: {wall:.1f} s "
          f"(validation included), peak RSS {peak_mb:.0f} MB = {peak_mb * 1024 / a.n:.2f} kB per test, "
          f"results {out.stat().st_size / 1e6:.1f} MB")


if __name__ == "__main__":
    main()
