"""Per-step cost of every control method on every arm, side by side in one run, against the paper
arm's pinv step, and the reaching step's distance to its arithmetic limit.

Run with the project venv (one core: the thread counts are set to 1; ``--cpu N`` pins the process)::

    .venv/bin/python benchmarks/method_step.py [--arms planar arm_4dof ...] [--methods pinv oracle ...]
        [--iterations 20000] [--rounds 3] [--cpu 1] [--out docs/benchmarks/method_step.json]

Per arm (``--arms``: the paper's planar arm, the shipped 3-D arms, other projects' arms by their
``--arm`` names) a forward and an inverse model are trained once (``--iterations``, seed 0, N = 6400;
kept in ``benchmarks/results/method_step/``) and every method (``--methods``) runs the arm's suite
at test border 0.3 (the paper's 78 tests, 100 for any other arm) through
``tasks.closed_loop.run_suite`` with its default engine (``'auto'``: the batched engine wherever it
applies), after an untimed warm-up. The cells of all arms and methods are timed in ``--rounds``
interleaved rounds; each cell reports its median round. Per step means per test and step (the
suite's total steps):

- ``us/step``: wall time of the suite over its steps; ``x pinv``: over the paper arm's pinv step of
  the same run;
- the parts, with timers around them (about 1 us per call): ``feed`` (the match sets of the learned
  model, or MuJoCo's true Jacobians, for all running tests: ``tasks.feeds``), ``controller``
  (``Controller.commands``, or one call per test in the sequential engine, with what it calls: a
  planner's simulation and search, mink's QP), ``plant`` (``Plant.step_many`` / ``ArmPhysics.move``:
  clipping and MuJoCo's kinematics) and ``loop`` (the rest: the episode's rules, trajectories,
  records); ``matching`` is XCSF's matching wherever it runs (inside the feed, or a planner's);
  ``ctrl x pinv``: the controller part over the paper arm's pinv controller part;
- the distance to the arithmetic limit: the floating-point operations of one step, counted for
  XCSF's matching (``N_macro (2 k^2 + k)``, as ``limits.py`` counts it) and the match set's maps
  (``|M| d n``: the scaling to per-radian maps), the controller (``controller_flops``: the closed
  forms of the paper's 2x3 maps, and on other shapes the mean map, the damped Gram matrix and its
  LU solve, an R-SVD of ``6 n d^2 + 20 d^3`` for the pseudo-inverse of the null space, per member
  solves of the zero-joint method (Cramer's rule for d = 2 and 3), the transpose method's binary
  doubling), the true Jacobian
  (``mj_comPos`` and ``mj_jac``, estimated from the model's sizes, ``jacobian_flops``) and MuJoCo's
  placement (``mj_kinematics``, ``kinematics_flops``); mink's QP and the planners' search are not
  counted (``-``). At this core's multiply-add peak (``limits.peak``, measured before and after the
  run) they would take ``us at peak``; ``x peak`` is the measured step over it.
"""

from __future__ import annotations

import os

for _k in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMBA_NUM_THREADS"):
    os.environ[_k] = "1"
os.environ.setdefault("MUJOCO_GL", "disable")

import argparse
import gc
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
for _p in (ROOT, HERE):
    if _p not in sys.path:
        sys.path.insert(0, _p)

from _common import Timers, loadavg, machine_meta, render_table, shown, write_json

ARMS = ("planar", "arm_4dof", "arm_7dof", "dm_control:reacher", "dm_control:manipulator", "gymnasium:reacher",
        "gymnasium:pusher")
METHODS = ("zero", "transpose", "pinv", "oracle", "inverse-xcsf", "mink", "plan", "plan-oracle")
PARTS = ("feed", "controller", "plant", "loop")
MODELS = os.path.join(HERE, "results", "method_step")
DEFAULT_OUT = os.path.join(ROOT, "docs", "benchmarks", "method_step.json")


# --------------------------------------------------------------------------------------------------
# floating-point operations of one step


def svd_flops(rows: int, cols: int) -> int:
    """An R-SVD (Golub & Van Loan) of a rows x cols matrix with its thin factors: 6 m n^2 + 20 n^3
    for m = the larger, n = the smaller dimension."""
    m, n = max(rows, cols), min(rows, cols)
    return 6 * m * n * n + 20 * n ** 3


def controller_flops(method: str, d: int, n: int, members: float, iterations: int = 100) -> float | None:
    """Floating-point operations of one episode's controller step on maps of d hand dimensions and n
    joints from a match set of ``members`` (module docstring); None where not counted (mink's QP,
    the planners)."""
    rescale = 3 * n + 1
    mean = 2 * members * d * n
    if method in ("pinv", "oracle"):
        if (d, n) == (2, 3):  # closed forms: Gram 2x2 (15), solve (10), J^T y (9), cross product and projection (40)
            return mean + 15 + 10 + 9 + 6 * n + 40 + rescale
        gram = 2 * d * d * n + d
        solve = 2 * d ** 3 // 3 + 2 * d * d
        null = svd_flops(d, n) + 2 * n * d * d + 4 * d * n + 3 * n  # pinv(J), then z - pinv(J) (J z)
        return mean + gram + solve + 2 * d * n + 6 * n + null + rescale
    if method == "zero":
        if d == 2:  # Cramer's rule on the 2x2 block, as the paper's 2x3 kernel
            return members * 20 + rescale
        if d == 3:  # the 9 cofactors (27), det (5), size and its ^3/2 (20), adj(A) d / det (18), weight (7)
            return members * 77 + rescale
        return members * (4 * d ** 3 // 3 + 2 * d * d + 2 * d) + rescale  # det and solve per member
    if method == "transpose":
        bits = max(iterations.bit_length() - 1, 0)
        if (d, n) == (2, 3):
            return members * (15 + 2 * 24 * bits + 12) + rescale  # binary doubling of the 2x2 series
        sym = d * (d + 1) // 2  # binary doubling of the d x d series: the symmetric B's entries
        gram = d * n + sym * (2 * n - 1) + sym + d  # scale * J, W W^T, B = I - rate G, rate d
        step = (2 * d * d + d + sym * (2 * d - 1)) + (2 * d * d + sym * (2 * d - 1))  # doubling, extra step
        return members * (gram + bits * step + d * n + 2 * d * n + 1) + rescale  # W^T v, weighted
    if method == "inverse-xcsf":
        pinv = svd_flops(n, d) + 2 * n * d * d
        return mean + 2 * n * d + pinv + 2 * n * n * d + n + 2 * n * n + 6 * n + rescale
    return None


def kinematics_flops(nbody: int, njnt: int, ngeom: int, nsite: int) -> int:
    """MuJoCo's ``mj_kinematics``, estimated from the model's sizes: per body the frame's position
    and orientation (18 + 28), normalising and converting its quaternion (12 + 30); per joint its
    anchor, axis and rotation (about 90); per geom and site its position and orientation (18 + 45)."""
    return 88 * nbody + 90 * njnt + 63 * (ngeom + nsite)


def jacobian_flops(nbody: int, nv: int) -> int:
    """``mj_comPos`` (centres of mass and the motion subspaces: about 60 per body and 30 per dof)
    and ``mj_jac`` at one point (a cross product and sums per dof: about 20), estimated."""
    return 60 * nbody + 30 * nv + 20 * nv


# --------------------------------------------------------------------------------------------------
# timing


def _install(t: Timers, matched: list) -> None:
    """The timers of the module docstring's parts, on whichever of the engines' entry points exist."""
    from control import direct_inverse, inverse, planned
    from tasks import anchors, closed_loop, feeds, physics, plant
    from xcsf import learning

    for cls in (feeds.ForwardFeed, feeds.InverseFeed, feeds.TrueFeed):
        for name in ("at", "batch", "at_angles"):
            t.wrap(cls, name, "feed")
    for cls in (inverse.Controller, planned.PlannedReach, direct_inverse.LocalInverse, anchors.MinkInverse):
        for name in ("__call__", "commands"):
            t.wrap(cls, name, "controller")
    t.wrap(plant.Plant, "step_many", "plant")
    t.wrap(physics.ArmPhysics, "move", "plant")
    t.wrap(closed_loop, "run_batched", "batched")
    t.wrap(closed_loop, "_batched_records", "batched")  # run_suite's batched engine (a generator: counted, not timed)
    original_sets, original_set = learning.match_sets, learning.match_set

    def match_sets(*args, **kw):  # also counts the members, for the mean match set
        rows, offsets = original_sets(*args, **kw)
        matched[0] += int(offsets[-1])
        matched[1] += len(offsets) - 1
        return rows, offsets

    def match_set(*args, **kw):
        rows = original_set(*args, **kw)
        matched[0] += len(rows)
        matched[1] += 1
        return rows

    t.patch(learning, "match_sets", match_sets)
    t.patch(learning, "match_set", match_set)
    t.wrap(learning, "match_sets", "matching")
    t.wrap(learning, "match_set", "matching")


# --------------------------------------------------------------------------------------------------
# the arms and their models


def arm_spec(arm: str):
    """None for the paper's arm, else the ``ArmSpec`` an ``--arm`` name gives."""
    if arm == "planar":
        return None
    from tasks.arm_spec import ArmSpec
    from tasks.arms import named_arm

    path, choices = named_arm(arm)
    return ArmSpec.from_mjcf(path, **choices)


def model_of(arm: str, spec, iterations: int, inverse: bool):
    from tasks.learned.loader import load_model
    from tasks.training import train_arm_model

    path = os.path.join(MODELS, f"{arm.replace(':', '_')}_{'inverse' if inverse else 'forward'}_{iterations}.npz")
    if os.path.exists(path):
        return load_model(path)
    print(f"training the {'inverse' if inverse else 'forward'} model of {arm}, {iterations:,} iterations ...",
          file=sys.stderr, flush=True)
    model = train_arm_model(iterations, 0, arm=spec, inverse=inverse)
    os.makedirs(MODELS, exist_ok=True)
    model.save(path)
    return model


def applies(method: str, spec) -> bool:
    """The zero-joint method needs n = d or d + 1 joints; every other method runs on any arm."""
    return method != "zero" or spec is None or spec.n_joints - spec.hand_dims in (0, 1)


def run_cell(arm, spec, method, model, tests) -> dict:
    from tasks.closed_loop import run_suite

    matched = [0, 0]
    with Timers(PARTS[:-1] + ("matching", "batched")) as t:
        _install(t, matched)
        gc.collect()
        load = os.getloadavg()[0]
        w0, c0 = time.perf_counter(), time.process_time()
        summary, records = run_suite(model, method, tests, arm=spec)
        wall, cpu = time.perf_counter() - w0, time.process_time() - c0
        tot = dict(t.total)
    steps = max(sum(r["steps"] for r in records), 1)
    parts = {p: tot[p] for p in PARTS[:-1]}
    parts["loop"] = wall - sum(parts.values())
    return {"arm": arm, "method": method, "engine": "batched" if t.calls["batched"] > 0 else "sequential",
            "wall_s": wall, "cpu_s": cpu, "steps": steps, "n_tests": len(tests), "n_success": summary["n_success"],
            "us_per_step": 1e6 * wall / steps, "us_per_step_by_part": {p: 1e6 * v / steps for p, v in parts.items()},
            "matching_us_per_step": 1e6 * tot["matching"] / steps,
            "mean_match_set": matched[0] / matched[1] if matched[1] else 0.0, "loadavg": round(load, 2)}


def step_flops(cell: dict, physics, model) -> dict:
    """The counted operations of one step of ``cell`` (module docstring): matching, maps, controller,
    true Jacobian, placement; ``total`` None where the controller is not counted."""
    m = physics.model.ptr
    d, n = physics.spec.hand_dims, physics.spec.n_joints
    method = cell["method"]
    members = cell["mean_match_set"]
    out = {"placement": kinematics_flops(m.nbody, m.njnt, m.ngeom, m.nsite)}
    if method in ("oracle", "mink", "plan-oracle"):
        out["true_jacobian"] = jacobian_flops(m.nbody, m.nv) + out["placement"]
        members = 1.0
    else:
        pop = model.xcsf.population_
        k = pop.center.shape[1]
        out["matching"] = model.n_macro * (2 * k * k + k)
        out["maps"] = members * d * n
    out["controller"] = controller_flops(method, d, n, members)
    out["total"] = None if out["controller"] is None else float(sum(out.values()))
    return out


# --------------------------------------------------------------------------------------------------


def _median_cell(runs: list[dict]) -> dict:
    ordered = sorted(runs, key=lambda r: r["us_per_step"])
    cell = dict(ordered[len(ordered) // 2])
    cell["rounds_us_per_step"] = [r["us_per_step"] for r in runs]
    return cell


def table(cells: list[dict]) -> str:
    head = ["arm", "d x n", "method", "engine", "steps", "us/step", "x pinv", *[f"{p} us" for p in PARTS],
            "matching us", "ctrl x pinv", "flops/step", "us at peak", "x peak"]
    rows = [head]
    for c in cells:
        if c.get("skipped"):
            rows.append([c["arm"], c["shape"], c["method"], "-", "-", "n/a", *["-"] * (len(head) - 6)])
            continue
        lim = c["limit"]
        rows.append([c["arm"], c["shape"], c["method"], c["engine"], f"{c['steps']:,}", f"{c['us_per_step']:.1f}",
                     f"{c['x_paper_pinv']:.2f}", *[f"{c['us_per_step_by_part'][p]:.1f}" for p in PARTS],
                     f"{c['matching_us_per_step']:.1f}", f"{c['controller_x_paper_pinv']:.2f}",
                     "-" if lim["flops"] is None else f"{lim['flops']:,.0f}",
                     "-" if lim["flops"] is None else f"{lim['us_at_peak']:.2f}",
                     "-" if lim["flops"] is None else f"{lim['x_peak']:.1f}"])
    return render_table(rows, left=4)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--arms", nargs="+", default=list(ARMS))
    ap.add_argument("--methods", nargs="+", default=list(METHODS))
    ap.add_argument("--iterations", type=int, default=20_000, help="training of each arm's models")
    ap.add_argument("--border", type=float, default=0.3)
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--cpu", type=int, default=None, help="pin the process to this CPU")
    ap.add_argument("--out", default=DEFAULT_OUT)
    a = ap.parse_args(argv)
    if "planar" not in a.arms or "pinv" not in a.methods:
        ap.error("the ratios are against the paper arm's pinv step: keep 'planar' in --arms and 'pinv' in --methods")
    if a.rounds < 1:
        ap.error(f"--rounds must be >= 1, got {a.rounds}")
    if a.cpu is not None:
        os.sched_setaffinity(0, {a.cpu})

    from limits import _mul_add_chains, peak

    from tasks import reaching
    from tasks.closed_loop import run_suite
    from tasks.methods import METHODS as REGISTRY
    from tasks.physics import load_physics

    unknown = [m for m in a.methods if m not in REGISTRY]
    if unknown:
        ap.error(f"unknown method(s) {', '.join(unknown)}; known: {', '.join(REGISTRY)}")
    meta = machine_meta(sys.argv[1:] if argv is None else argv)
    meta.update(iterations=a.iterations, test_border=a.border, rounds=a.rounds, cpu=a.cpu)
    arms = {}
    for arm in a.arms:
        spec = arm_spec(arm)
        physics = load_physics(spec) if spec is not None else load_physics()
        arms[arm] = {"spec": spec, "physics": physics, "tests": reaching.suite_tests(a.border, spec),
                     "forward": model_of(arm, spec, a.iterations, False),
                     "inverse": model_of(arm, spec, a.iterations, True)}
    cells = [(arm, m) for arm in a.arms for m in a.methods]

    def model_for(arm, method):
        kind = REGISTRY[method].model_kind
        return None if kind is None else arms[arm]["forward" if kind == "forward" else "inverse"]

    for arm, method in cells:  # warm-up: numba, MuJoCo, numpy paths, the planners' graphs
        if applies(method, arms[arm]["spec"]):
            run_suite(model_for(arm, method), method, arms[arm]["tests"][:3], arm=arms[arm]["spec"], max_steps=20)
    peak_before = peak(_mul_add_chains)
    runs = {c: [] for c in cells}
    for r in range(a.rounds):
        for arm, method in cells:
            if applies(method, arms[arm]["spec"]):
                print(f"round {r + 1}/{a.rounds}: {arm} {method} ...", file=sys.stderr, flush=True)
                runs[(arm, method)].append(run_cell(arm, arms[arm]["spec"], method, model_for(arm, method),
                                                    arms[arm]["tests"]))
    peak_after = peak(_mul_add_chains)
    top = 0.5 * (peak_before + peak_after)
    out = []
    base = _median_cell(runs[("planar", "pinv")])
    for arm, method in cells:
        spec = arms[arm]["physics"].spec
        shape = f"{spec.hand_dims}x{spec.n_joints}"
        if not runs[(arm, method)]:
            out.append({"arm": arm, "method": method, "shape": shape, "skipped": "the zero-joint method needs n = d "
                        "or d + 1 joints"})
            continue
        cell = _median_cell(runs[(arm, method)])
        cell["shape"] = shape
        cell["x_paper_pinv"] = cell["us_per_step"] / base["us_per_step"]
        cell["controller_x_paper_pinv"] = (cell["us_per_step_by_part"]["controller"]
                                           / base["us_per_step_by_part"]["controller"])
        flops = step_flops(cell, arms[arm]["physics"], model_for(arm, method))
        at_peak = None if flops["total"] is None else 1e6 * flops["total"] / top
        cell["limit"] = {"flops_by_part": flops, "flops": flops["total"], "us_at_peak": at_peak,
                         "x_peak": None if at_peak is None else cell["us_per_step"] / at_peak}
        out.append(cell)
    meta.update(loadavg_end=loadavg(), peak_flops_mul_add=top, peak_before=peak_before, peak_after=peak_after,
                models={arm: {"forward_macro": v["forward"].n_macro, "inverse_macro": v["inverse"].n_macro}
                        for arm, v in arms.items()})
    write_json(a.out, {"meta": meta, "cells": out})
    print(f"per test and step, the suites at test border {a.border:g} (the paper's 78 tests, 100 on the other arms); "
          f"models of {a.iterations:,} iterations; median of {a.rounds} interleaved rounds; one core"
          + (f" (CPU {a.cpu})" if a.cpu is not None else ""))
    print(table(out))
    print(f"x pinv: against the paper arm's pinv step ({base['us_per_step']:.1f} us, its controller "
          f"{base['us_per_step_by_part']['controller']:.1f} us); peak {top / 1e9:.1f} Gflop/s "
          f"({peak_before / 1e9:.1f} before, {peak_after / 1e9:.1f} after)")
    print(f"load average (1, 5, 15 min): start {meta['loadavg_start']}, end {meta['loadavg_end']}")
    print(f"written to {shown(a.out)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
