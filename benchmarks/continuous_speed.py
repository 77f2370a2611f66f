"""The continuous plant's speed: simulated seconds per wall second of each arm's suite at a control
rate, on one core (the project's floor: the paper's arm at 50 Hz at least 100x real time).

Per arm: a forward model (the paper's arm: the main job's, 60k iterations, seed 0; the others 50k,
N = 6400, trained here, not timed), then its suite (the paper's 78 tests, 100 random tests
otherwise) at test border 0.3 with pinv in the continuous plant, batched engine (one MuJoCo state
per test, ``tasks.fleet``) and, for the paper's arm, the sequential one (the dm_control task's
loop) beside it; each run ``--repeats`` times, the fastest kept. Columns: the simulated time of all
the tests, the wall time, their ratio, the wall time per control period of one test, and the share
of it spent in MuJoCo's physics steps (measured by stepping the same tests' arms the same number of
periods with a small constant command: the fleet's state swaps, the drive's ramp, MuJoCo's steps)::

    MUJOCO_GL=disable .venv/bin/python benchmarks/continuous_speed.py [--rate 50] [--arms planar 4dof ...]
        [--repeats 3] [--out docs/benchmarks/continuous_speed.json]
"""
from __future__ import annotations

import argparse
import os
import sys
import time

os.environ.setdefault("MUJOCO_GL", "disable")
HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
for p in (ROOT, HERE):
    if p not in sys.path:
        sys.path.insert(0, p)

import numpy as np  # noqa: E402
from _common import machine_meta, render_table, shown, write_json  # noqa: E402

from tasks import reaching  # noqa: E402
from tasks.arm_spec import ArmSpec  # noqa: E402
from tasks.arms import named_arm  # noqa: E402
from tasks.closed_loop import run_suite  # noqa: E402
from tasks.fleet import ArmFleet  # noqa: E402
from tasks.physics import load_physics  # noqa: E402
from tasks.training import train_arm_model  # noqa: E402

ARMS = ("planar", "4dof", "7dof", "dm_control:reacher", "dm_control:manipulator", "gymnasium:reacher",
        "gymnasium:pusher")


def _arm(name):
    if name == "planar":
        return None
    path, choices = named_arm(name)
    return ArmSpec.from_mjcf(path, **choices)


def _physics_share(spec, tests, rate, periods) -> float:
    """Wall seconds of the physics alone: the tests' arms stepped ``periods`` control periods each
    with a constant small command (the drive's ramp and MuJoCo's steps, nothing else)."""
    physics = load_physics(spec) if spec is not None else load_physics()
    physics.set_control_rate(rate)
    fleet = ArmFleet(physics, len(tests))
    dims = physics.spec.hand_dims
    fleet.reset([t.start for t in tests], np.array([t.goal for t in tests]).reshape(len(tests), dims))
    periods = np.asarray(periods)
    u = np.full((len(tests), physics.spec.n_joints), 0.01)
    t0 = time.perf_counter()
    for k in range(int(periods.max())):
        rows = np.flatnonzero(periods > k)
        fleet.step(rows, u[rows])
    return time.perf_counter() - t0


def measure(name, rate, repeats):
    spec = _arm(name)
    model = train_arm_model(60_000 if spec is None else 50_000, 0, arm=spec)
    tests = reaching.suite_tests(0.3, spec)
    rows = []
    for engine in (("batched", "sequential") if spec is None else ("batched",)):
        best = None
        for _ in range(repeats):
            summary, records = run_suite(model, "pinv", tests, arm=spec, plant_mode="continuous", control_rate=rate,
                                         engine=engine, trajectories=False)
            if best is None or summary["wall_time_s"] < best[0]["wall_time_s"]:
                best = (summary, records)
        summary, records = best
        simulated = sum(r["time_s"] for r in records)
        periods = [r["steps"] for r in records]
        physics = min(_physics_share(spec, tests, rate, periods) for _ in range(repeats))
        wall = summary["wall_time_s"]
        rows.append({"arm": name, "engine": engine, "rate_hz": rate, "tests": len(tests),
                     "reached": summary["n_success"], "simulated_s": simulated, "wall_s": wall,
                     "real_time_factor": simulated / wall, "us_per_test_period": 1e6 * wall / sum(periods),
                     "physics_share": physics / wall})
        print(f"{name} {engine}: {simulated:.1f} simulated s in {wall:.2f} s ({simulated / wall:.0f}x real time)",
              file=sys.stderr, flush=True)
    return rows


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--rate", type=float, default=50.0)
    p.add_argument("--arms", nargs="+", default=list(ARMS))
    p.add_argument("--repeats", type=int, default=3)
    p.add_argument("--out", default=os.path.join(ROOT, "docs", "benchmarks", "continuous_speed.json"))
    a = p.parse_args(argv)
    meta = machine_meta(sys.argv)
    run_suite(None, "oracle", reaching.suite_tests(0.3)[:2], plant_mode="continuous")  # imports and compiles
    rows = [r for name in a.arms for r in measure(name, a.rate, a.repeats)]
    header = ["arm", "engine", "tests", "reached", "simulated s", "wall s", "x real time", "us/test-period",
              "physics"]
    body = [[r["arm"], r["engine"], str(r["tests"]), str(r["reached"]), f"{r['simulated_s']:.1f}", f"{r['wall_s']:.2f}",
             f"{r['real_time_factor']:.0f}", f"{r['us_per_test_period']:.1f}", f"{100 * r['physics_share']:.0f}%"]
            for r in rows]
    print(f"pinv in the continuous plant at {a.rate:g} Hz, one process")
    print(render_table([header] + body, left=2))
    meta["loadavg_end"] = list(os.getloadavg())
    write_json(a.out, {"meta": meta, "rate_hz": a.rate, "rows": rows})
    print(f"written: {shown(a.out)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
