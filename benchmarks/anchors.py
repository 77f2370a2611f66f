"""The two ceilings side by side on the paper's arm: ``oracle`` (the project's damped pseudo-inverse
on MuJoCo's true Jacobian) and ``mink`` (mink's differential IK, ``tasks.anchors.MinkInverse``).

For each test border (default 0.3 and 0.1) both run the 78 tests of ``tasks.reaching.suite_tests``
in the sequential closed loop (``run_episode``, one physics for all tests, kinematic plant): each is
a method of the testbed's list (``tasks.methods``) on the true Jacobian, run by
``run_suite(None, method, tests)``. The table shows tests reached, mean path efficiency (over the
reached tests), mean steps (all tests), outcomes, and the wall and CPU time per control step (the
whole loop: controller, task, plant)::

    MUJOCO_GL=disable .venv/bin/python benchmarks/anchors.py [--borders 0.3 0.1] [--out FILE.json]
"""
from __future__ import annotations

import argparse
import json
import os
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
if ROOT not in sys.path:
    sys.path.insert(0, ROOT)

from tasks import reaching
from tasks.closed_loop import run_suite

#: the two ceilings: the project's pseudo-inverse and mink's IK, both on the plant's true kinematics
METHODS = ("oracle", "mink")


def measure(border: float) -> list[dict]:
    tests = reaching.suite_tests(border)
    rows = []
    for method in METHODS:
        cpu = time.process_time()
        summary, records = run_suite(None, method, tests, engine="sequential")
        cpu = time.process_time() - cpu
        steps = sum(r["steps"] for r in records)
        rows.append({"border": border, "method": summary["method"], "reached": summary["n_success"],
                     "tests": summary["n_tests"], "mean_path_efficiency": summary["mean_path_efficiency"],
                     "mean_steps": summary["mean_steps"],
                     "outcomes": {k: v for k, v in summary["outcomes"].items() if v},
                     "us_per_step": 1e6 * summary["wall_time_s"] / steps, "cpu_us_per_step": 1e6 * cpu / steps})
    return rows


def table(rows: list[dict]) -> str:
    lines = [f"{'border':>6} {'method':<7} {'reached':>8} {'path eff':>9} {'steps':>7} {'us/step':>8} "
             f"{'cpu us/step':>11}  outcomes"]
    for r in rows:
        eff = "-" if r["mean_path_efficiency"] is None else f"{r['mean_path_efficiency']:.5f}"
        lines.append(f"{r['border']:>6g} {r['method']:<7} {r['reached']:>4}/{r['tests']:<3} {eff:>9} "
                     f"{r['mean_steps']:>7.1f} {r['us_per_step']:>8.0f} {r['cpu_us_per_step']:>11.0f}  "
                     + ", ".join(f"{k} {v}" for k, v in r["outcomes"].items()))
    return "\n".join(lines)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--borders", type=float, nargs="+", default=[0.3, 0.1])
    parser.add_argument("--out", help="also write the rows as JSON to this file")
    args = parser.parse_args(argv)
    warm = reaching.suite_tests(0.3)[:1]  # warm-up: imports, numba's cache, the first QP
    for method in METHODS:
        run_suite(None, method, warm, engine="sequential")
    rows = [row for border in args.borders for row in measure(border)]
    print(table(rows))
    print(f"load average {os.getloadavg()[0]:.2f} (per-step times are of the whole loop on this machine)")
    if args.out:
        with open(args.out, "w") as f:
            json.dump(rows, f, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())
