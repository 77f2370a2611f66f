"""The direct inverse model beside the forward-model methods (issue 14 item 3): a forward and an
inverse model of the same arm trained from the same seed, so from the very same babbling samples
(``tasks.training.sample_rng``), evaluated at several training lengths on the arm's suite at
several test borders: success, path efficiency, steps, population size, prediction error; and the
oracle (the true Jacobian) once per border as the ceiling.

    python -m tasks.experiments.inverse_compare --iterations 10000 20000 60000 100000 \\
        --test-borders 0.3 0.1 --contexts posture posture+direction --out results/inverse/compare.json

Prints the table (``tasks.results.format_table`` per training length) and writes the JSON.
"""
from __future__ import annotations

import argparse
import os
import sys
import time

os.environ.setdefault("MUJOCO_GL", "disable")

import numpy as np  # noqa: E402

from tasks import (
    paper_arm,
    reaching,  # noqa: E402
)
from tasks.babbling import sample_training_data
from tasks.closed_loop import run_suite  # noqa: E402
from tasks.learned.inverse import noise_floor  # noqa: E402
from tasks.physics import arm_physics, control_ranges, load_physics, utility_physics
from tasks.plant import Plant
from tasks.postures import denormalise_posture
from tasks.results import format_table  # noqa: E402
from tasks.training import continue_training, make_arm_model, prediction_error, sample_rng  # noqa: E402

__all__ = ["FORWARD_METHODS", "INVERSE_VARIANTS", "compare_inverse", "babbling_noise_floor", "main"]

FORWARD_METHODS = ("zero", "transpose", "pinv")
#: the inverse method's rows: (row name, controller keywords)
INVERSE_VARIANTS = (("inverse-xcsf", {}), ("inverse-xcsf/no-null", {"null_gain": 0.0}))
#: row-name suffix of an inverse model's context (``tasks.inverse_model.CONTEXTS``)
CONTEXT_TAGS = {"posture": "", "posture+direction": "[dir]"}


def babbling_noise_floor(n: int = 5000, seed: int = 0, train_border: float = 0.1, arm=None) -> float:
    """``tasks.inverse_model.noise_floor`` on ``n`` fresh babbling samples of the arm (true Jacobian
    from MuJoCo at each posture): the error no inverse model can go below, in its target units."""
    physics = load_physics(arm or paper_arm.MODEL_PATH)  # its own: set_posture moves it
    plant = Plant("kinematic", physics=utility_physics(arm)) if arm is not None else None
    ctx, change, hand = sample_training_data(n, train_border, np.random.default_rng([seed, 3]), plant=plant)
    postures = denormalise_posture(ctx, control_ranges(physics))
    jacobians = np.empty((n, physics.spec.hand_dims, physics.spec.n_joints))
    for i, p in enumerate(postures):
        physics.set_posture(p)
        jacobians[i] = physics.hand_jacobian()
    return noise_floor(change, hand, jacobians)


def compare_inverse(iterations=(10_000, 20_000, 60_000, 100_000), test_borders=(0.3, 0.1), seed: int = 0,
                    train_border: float = 0.1, arm=None, stream=sys.stdout, contexts=("posture",)) -> dict:
    """The comparison (module docstring) as a JSON-able dict: ``rows`` (one per training length,
    border and method: its summary plus ``iterations``, ``border``, ``model``, ``macro``,
    ``prediction_error``), ``noise_floor`` of the inverse targets, the configuration. ``contexts``:
    one inverse model per context (``CONTEXT_TAGS`` marks its rows), all from the same samples."""
    iterations = sorted(int(i) for i in iterations)
    if not iterations or iterations[0] < 1:
        raise ValueError(f"iterations must be positive counts, got {iterations}")
    tests = {b: reaching.suite_tests(b, arm) for b in test_borders}
    rows = []
    for b, ts in tests.items():
        s, _ = run_suite(None, "oracle", ts, arm=arm)
        rows.append({"iterations": None, "border": b, "model": None, "macro": None, **s})
    models = {"forward": make_arm_model(seed, train_border, arm=arm)}
    for c in contexts:
        models["inverse" + CONTEXT_TAGS[c]] = make_arm_model(seed, train_border, arm=arm, inverse=True,
                                                             inverse_context=c)
    rngs = {kind: sample_rng(seed) for kind in models}  # the same samples for both
    for it in iterations:
        train_s = {}
        for kind, model in models.items():
            t0 = time.perf_counter()
            continue_training(model, it - getattr(model.xcsf, "n_iter_", 0), rngs[kind], train_border)
            train_s[kind] = time.perf_counter() - t0
        errors = {kind: prediction_error(m, 5000, np.random.default_rng([seed, 2]), train_border)
                  for kind, m in models.items()}
        summaries = []
        for b, ts in tests.items():
            runs = [(m, "forward", m, {}) for m in FORWARD_METHODS] + [
                (name + CONTEXT_TAGS[c], "inverse" + CONTEXT_TAGS[c], "inverse-xcsf", kw)
                for c in contexts for name, kw in INVERSE_VARIANTS]
            for name, kind, method, kw in runs:
                model = models[kind]
                s, _ = run_suite(model, method, ts, arm=arm, controller_kwargs=kw)
                s["method"] = name
                rows.append({"iterations": it, "border": b, "model": kind, "macro": model.n_macro,
                             "prediction_error": errors[kind], "train_s": train_s[kind], **s})
                summaries.append({**s, "method": f"{name} @{b:g}"})
        if stream is not None:
            stream.write(format_table(summaries, title=f"{it} iterations: " + ", ".join(
                f"{k} {m.n_macro} macro (error {errors[k]:.3g})" for k, m in models.items())) + "\n\n")
            stream.flush()
    floor = babbling_noise_floor(seed=seed, train_border=train_border, arm=arm)
    return {"arm": str(arm_physics(arm).spec.path.name), "seed": seed, "train_border": train_border,
            "iterations": iterations, "test_borders": list(test_borders), "noise_floor": floor,
            "contexts": list(contexts), "inverse_eps0": models["inverse" + CONTEXT_TAGS[contexts[0]]].info["eps0"],
            "rows": rows}


def summary_table(result: dict) -> str:
    """One line per method and border: reached / path efficiency at each training length, and macro."""
    its = result["iterations"]
    head = f"{'method':<22}{'border':>7}" + "".join(f"{f'{i // 1000}k':>15}" for i in its)
    lines = [head, "-" * len(head)]
    by = {}
    for r in result["rows"]:
        by.setdefault((r["method"], r["border"]), {})[r["iterations"]] = r
    for (method, b), cells in by.items():
        def cell(r):
            pe = r["mean_path_efficiency"]
            return f"{r['n_success']}/{r['n_tests']} {'-' if pe is None else f'{pe:.3f}'}"
        if None in cells:
            lines.append(f"{method:<22}{b:>7g}" + f"{cell(cells[None]):>15}" * len(its))
        else:
            lines.append(f"{method:<22}{b:>7g}" + "".join(f"{cell(cells[i]):>15}" for i in its))
    kinds = dict.fromkeys(r["model"] for r in result["rows"] if r["model"] is not None)
    macro = {k: [next(r["macro"] for r in result["rows"] if r["iterations"] == i and r["model"] == k) for i in its]
             for k in kinds}
    for k, v in macro.items():
        lines.append(f"{'macro (' + k + ')':<29}" + "".join(f"{m:>15}" for m in v))
    lines.append(f"noise floor of the inverse targets: {result['noise_floor']:.4f} (eps0 {result['inverse_eps0']:g})")
    return "\n".join(lines)


def main(argv=None) -> tuple[dict, str]:
    """Runs the comparison the command line asks for; returns (result, where it was written)."""
    from xcsf._files import check_output_file, write_json

    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--iterations", type=int, nargs="+", default=[10_000, 20_000, 60_000, 100_000])
    p.add_argument("--test-borders", type=float, nargs="+", default=[0.3, 0.1])
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--contexts", nargs="+", choices=tuple(CONTEXT_TAGS), default=["posture"],
                   help="one inverse model per context (default: posture)")
    p.add_argument("--arm", default=None, help="an MJCF file or shipped arm name (default: the paper's arm)")
    p.add_argument("--out", required=True)
    a = p.parse_args(argv)
    out = check_output_file(a.out, "--out")
    arm = None if a.arm is None else str(arm_physics(a.arm).spec.path)
    result = compare_inverse(a.iterations, a.test_borders, a.seed, arm=arm, contexts=tuple(a.contexts))
    write_json(out, result, indent=1)
    return result, out


if __name__ == "__main__":
    result, written = main()
    print(summary_table(result))
    print(f"written: {written}")
