"""Writes ``reference_commands.npz``: the commands the four controllers gave, before the redundancy
options (``secondary=``, ``locked_joints=``) existed, on a few hundred random inputs.

    python tests/control/make_reference_commands.py            # refuses to overwrite
    python tests/control/make_reference_commands.py --force

The file holds the inputs (so the test does not depend on numpy's random streams), the controller
settings and the commands: one call after another on one controller (the zero-joint turn advances),
``raw_command`` on a fresh one, and ``commands`` on batches of episodes. ``test_reference_commands.py``
runs the same calls on today's code and demands the same bits. Run this script only on code whose
commands are known to be right (it was run on commit 410984d, before the redundancy options).
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parents[1]))

from tests.control._arms import make_controller  # noqa: E402

FIXTURE = HERE / "reference_commands.npz"
CALLS = 20  # single calls per shape
SIZES = (3, 0, 1, 5, 2, 4)  # match-set sizes of one batch: an empty one among them
STEPS = 3  # batched steps (the zero-joint turn advances once per step)

#: (M, d, n) of the single calls; the paper's 2x3 maps take the closed-form kernels, the rest ``_nd``
SHAPES = ((1, 2, 3), (3, 2, 3), (12, 2, 3), (5, 3, 4), (4, 2, 5), (6, 3, 7), (3, 2, 2), (1, 3, 1))

#: (method, keyword arguments) of every controller checked; ``joint_ranges_deg`` is added per shape
SETTINGS = (
    ("zero", {}), ("zero", {"norm": "l1"}), ("zero", {"singular_tol": 1e-4}),
    ("transpose", {}), ("transpose", {"units": "degree"}), ("transpose", {"iterations": 7, "rate": 0.1}),
    ("pinv", {}), ("pinv", {"damping": 0.0}), ("pinv", {"null_gain": 0.5}), ("pinv", {"null_gain": 0.0}),
    ("pinv", {"norm": "l1", "step_deg": 2.5}),
    ("oracle", {}), ("oracle", {"damping": 0.0}),
)


def _jacobians(rng, shape):
    """Random maps, for the paper's shape with near-singular, rank-1 and zero ones among them."""
    J = rng.normal(scale=1.5, size=shape)
    if shape[1:] == (2, 3):
        for i in range(shape[0]):
            kind = rng.integers(0, 6)
            if kind == 1:  # near-singular
                J[i, 1] = -0.75 * J[i, 0] + 10.0 ** rng.uniform(-12, -7) * rng.normal(size=3)
            elif kind == 2:  # rank 1, exactly
                J[i, 1] = 2.0 * J[i, 0]
            elif kind == 3 and rng.uniform() < 0.3:
                J[i] = 0.0
            elif kind == 3:
                J[i, 1] = 0.0
    return J


def _ranges(n):
    if n == 3:
        return np.array([[-60.0, 150.0], [0.0, 150.0], [-10.0, 150.0]])  # the paper's
    return np.stack([np.linspace(-90.0, -10.0, n), np.linspace(20.0, 140.0, n)], axis=1)


def make_inputs(seed=20240601):
    """Every input array, keyed ``{shape}/{name}``."""
    rng = np.random.default_rng(seed)
    out = {}
    for shape in SHAPES:
        M, d, n = shape
        key = "x".join(map(str, shape))
        ranges = _ranges(n)
        out[f"{key}/ranges"] = ranges
        out[f"{key}/J"] = np.stack([_jacobians(rng, shape) for _ in range(CALLS)])
        out[f"{key}/num"] = rng.integers(1, 9, (CALLS, M)).astype(float)
        fit = rng.uniform(0, 1, (CALLS, M))
        fit[rng.uniform(size=CALLS) < 0.2] = 0.0  # all-zero fitness: pinv falls back to numerosity
        out[f"{key}/fit"] = fit
        # postures inside the ranges, and a few on or near a limit
        q = rng.uniform(ranges[:, 0], ranges[:, 1], (CALLS, n))
        q[:3] = ranges[:, 1] - rng.uniform(0, 2, (3, n))
        out[f"{key}/posture"] = q
        out[f"{key}/hand"] = rng.normal(size=(CALLS, d))
        goal = rng.normal(size=(CALLS, d))
        goal[-1] = out[f"{key}/hand"][-1]  # goal at hand: zero command
        out[f"{key}/goal"] = goal
        total = sum(SIZES)
        out[f"{key}/bJ"] = _jacobians(rng, (total, d, n))
        out[f"{key}/bnum"] = rng.integers(1, 9, total).astype(float)
        bfit = rng.uniform(0, 1, total)
        bfit[:SIZES[0]] = 0.0
        out[f"{key}/bfit"] = bfit
        out[f"{key}/bP"] = rng.uniform(ranges[:, 0], ranges[:, 1], (len(SIZES), n))
        out[f"{key}/bH"] = rng.normal(size=(len(SIZES), d))
        out[f"{key}/bG"] = rng.normal(size=(len(SIZES), d))
    return out


def applies(method, shape):
    """The zero-joint method was defined for n = d + 1 joints only."""
    return method != "zero" or shape[2] == shape[1] + 1


def run(inputs, settings, extra=None):
    """The commands of every setting on every shape it applies to, keyed ``{setting}/{shape}/{what}``.
    ``extra``: method name -> keyword arguments added to its controllers (the test passes the
    redundancy options' defaults explicitly)."""
    out = {}
    for s, (method, kw) in enumerate(settings):
        for shape in SHAPES:
            if not applies(method, shape):
                continue
            key = "x".join(map(str, shape))
            x = {name: inputs[f"{key}/{name}"] for name in ("ranges", "J", "num", "fit", "posture", "hand", "goal")}
            args = dict(kw, **(extra or {}).get(method, {}))
            if method in ("pinv", "oracle"):
                args["joint_ranges_deg"] = x["ranges"]
            called, fresh = make_controller(method, **args), make_controller(method, **args)
            cmds, raws = [], []
            for c in range(CALLS):
                one = [x[name][c] for name in ("J", "num", "fit", "posture", "hand", "goal")]
                cmds.append(called(*one))
                raws.append(fresh.raw_command(*one))
            out[f"{s}/{key}/call"] = np.array(cmds)
            out[f"{s}/{key}/raw"] = np.array(raws)
            batch = make_controller(method, **args)
            offsets = np.r_[0, np.cumsum(SIZES)]
            steps, models = [], []
            for _ in range(STEPS):
                u, has = batch.commands(inputs[f"{key}/bJ"], inputs[f"{key}/bnum"], inputs[f"{key}/bfit"], offsets,
                                        inputs[f"{key}/bP"], inputs[f"{key}/bH"], inputs[f"{key}/bG"])
                steps.append(u)
                models.append(has)
            out[f"{s}/{key}/batch"] = np.array(steps)
            out[f"{s}/{key}/has_model"] = np.array(models)
    return out


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--force", action="store_true", help="overwrite an existing fixture")
    if FIXTURE.exists() and not parser.parse_args().force:
        sys.exit(f"{FIXTURE} exists; --force overwrites it")
    inputs = make_inputs()
    commands = run(inputs, SETTINGS)
    np.savez_compressed(FIXTURE, settings=json.dumps(SETTINGS), **{f"in/{k}": v for k, v in inputs.items()},
                        **{f"out/{k}": v for k, v in commands.items()})
    print(f"wrote {FIXTURE}: {len(commands)} command arrays, "
          f"{sum(v.shape[0] * (v.shape[1] if v.ndim == 3 else 1) for v in commands.values())} commands")


if __name__ == "__main__":
    main()
