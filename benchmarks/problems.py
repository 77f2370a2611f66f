"""Benchmark problems shared by both sides of the throughput and compaction benchmarks.

Imported by ``peer_xcsf.py`` and ``peer_compaction.py`` (running in the PyPI-xcsf venv) and by
``ours_xcsf.py`` and ``compaction_functions.py`` (running in the project venv), so it must depend
on numpy only.

Classic XCSF function-approximation setting: conditions and predictions both
see the same input ``x`` drawn uniformly from ``[0, 1]^n``.

* ``sin2``: ``y = sin(2 pi (x1 + x2))``,            n = 2, m = 1
* ``sin3``: ``y = sin(2 pi (x1 + x2 + x3))``,       n = 3, m = 1
* ``lin5``: ``y_j = sum_i (j + 1) x_i / 5 + j``,    n = 5, m = 3 (j = 0, 1, 2)

Three 2-D benchmarks of the XCSF literature (``compaction_functions.py``), in the form of
XCSFJava 1.1 by Stalph & Butz (the code of Butz, Lanzi & Wilson 2008), whose ``examples/``
classes define them on ``u ~ U[0, 1]^2`` (copy read: github.com/ConflictedPhilosopher/PRBF,
``src/xcsf/examples/{SineInSine,CrossedRidge,RadialSine}.java`` and ``xcsf_functions.ini``,
which lists the formulas and sets the modifier ``m = 4``).  The paper's own text was not at hand:
its modifiers (the 4 below) are not verified against it.

* ``sine_in_sine``:  ``y = sin(4 pi (u1 + sin(pi u2)))``
* ``crossed_ridge``: ``y = max(exp(-10 x1^2), exp(-50 x2^2), 1.25 exp(-5 (x1^2 + x2^2)))`` with
  ``x = 2 u - 1`` (Schaal & Atkeson 1998's function on ``[-1, 1]^2``, mapped onto ``[0, 1]^2``)
* ``radial_sine``:   ``y = exp(-16 s / n) cos(2 pi 4 s)`` with ``s = sum_i (u_i - 0.5)^2``, n = 2

Data protocol (identical on both sides): ``make_data(problem, iterations,
seed)`` uses one ``numpy.random.default_rng(seed)`` and draws, in this order,
the training inputs ``(iterations, n)`` and then the test inputs
``(n_test, n)``.  Training presents each of the ``iterations`` fresh samples
exactly once, in order: one learning iteration per sample.
"""

from __future__ import annotations

import argparse

import numpy as np

N_TEST = 10_000


def _sin2(x: np.ndarray) -> np.ndarray:
    return np.sin(2.0 * np.pi * x.sum(axis=1, keepdims=True))


def _sin3(x: np.ndarray) -> np.ndarray:
    return np.sin(2.0 * np.pi * x.sum(axis=1, keepdims=True))


_LIN5_M = 3


def _lin5(x: np.ndarray) -> np.ndarray:
    s = x.sum(axis=1, keepdims=True) / x.shape[1]  # sum_i x_i / 5
    j = np.arange(_LIN5_M, dtype=float)[None, :]
    return (j + 1.0) * s + j


_MODIFIER = 4.0  # XCSFJava's xcsf_functions.ini: functionModifier = 4


def _sine_in_sine(u: np.ndarray) -> np.ndarray:
    return np.sin(_MODIFIER * np.pi * (u[:, :1] + np.sin(np.pi * u[:, 1:2])))


def _crossed_ridge(u: np.ndarray) -> np.ndarray:
    x = 2.0 * u[:, :2] - 1.0
    sq = x * x
    return np.maximum.reduce([np.exp(-10.0 * sq[:, :1]), np.exp(-50.0 * sq[:, 1:2]),
                              1.25 * np.exp(-5.0 * sq.sum(axis=1, keepdims=True))])


def _radial_sine(u: np.ndarray) -> np.ndarray:
    s = ((u - 0.5) ** 2).sum(axis=1, keepdims=True)
    return np.exp(-16.0 * s / u.shape[1]) * np.cos(2.0 * np.pi * _MODIFIER * s)


# name -> (input dimension n, output dimension m, target function)
PROBLEMS = {
    "sin2": (2, 1, _sin2),
    "sin3": (3, 1, _sin3),
    "lin5": (5, _LIN5_M, _lin5),
    "sine_in_sine": (2, 1, _sine_in_sine),
    "crossed_ridge": (2, 1, _crossed_ridge),
    "radial_sine": (2, 1, _radial_sine),
}
#: the literature benchmarks above (not the paper's f1-f3, not the throughput problems)
LITERATURE = ("sine_in_sine", "crossed_ridge", "radial_sine")


def dims(problem: str) -> tuple[int, int]:
    """Return ``(n_inputs, n_outputs)`` of a problem."""
    n, m, _ = PROBLEMS[problem]
    return n, m


def target(problem: str, x: np.ndarray) -> np.ndarray:
    """Noise-free target values, shape ``(len(x), m)``."""
    _, _, f = PROBLEMS[problem]
    return np.ascontiguousarray(f(np.asarray(x, dtype=float)), dtype=float)


def make_data(problem: str, iterations: int, seed: int, n_test: int = N_TEST):
    """Training and test data for one benchmark run.

    Returns ``(X_train, y_train, X_test, y_test)`` as C-contiguous float64
    arrays of shapes ``(iterations, n)``, ``(iterations, m)``,
    ``(n_test, n)`` and ``(n_test, m)``.
    """
    if problem not in PROBLEMS:
        raise ValueError(f"unknown problem {problem!r}; choose from {sorted(PROBLEMS)}")
    n, _, _ = PROBLEMS[problem]
    rng = np.random.default_rng(seed)
    x_train = np.ascontiguousarray(rng.random((iterations, n)))
    x_test = np.ascontiguousarray(rng.random((n_test, n)))
    return x_train, target(problem, x_train), x_test, target(problem, x_test)


def mean_abs_error(pred: np.ndarray, y: np.ndarray) -> float:
    """Mean absolute error over all samples and all outputs."""
    pred = np.asarray(pred, dtype=float).reshape(np.shape(y))
    return float(np.mean(np.abs(pred - y)))


def add_run_arguments(ap: argparse.ArgumentParser) -> None:
    """The command line both sides of the throughput benchmark share (``peer_xcsf.py``,
    ``ours_xcsf.py``): the problem, N, the iterations and the seed."""
    ap.add_argument("--problem", choices=sorted(PROBLEMS), default="sin2")
    ap.add_argument("--n-max", type=int, default=6400, help="N, max population (micro) size")
    ap.add_argument("--iterations", type=int, default=100_000)
    ap.add_argument("--seed", type=int, default=0)


def check_run_arguments(ap: argparse.ArgumentParser, a: argparse.Namespace) -> None:
    """Argparse's error unless ``--iterations`` and ``--n-max`` are positive."""
    if a.iterations < 1 or a.n_max < 1:
        ap.error("--iterations and --n-max must be positive")


def run_row(impl: str, problem: str, n_max: int, iterations: int, seed: int, train_s: float, train_cpu: float,
            pred: np.ndarray, y_test: np.ndarray, predict_s: float) -> dict:
    """The fields both sides of the throughput benchmark report for one run, in one order and
    rounding (``throughput.py`` sets them side by side): the training's wall and CPU seconds and
    rates, the test MAE (6 significant digits) and the predictions per second; each side adds its
    own fields after them."""
    return {
        "impl": impl,
        "problem": problem,
        "n_max": n_max,
        "iterations": iterations,
        "seed": seed,
        "train_seconds": round(train_s, 4),
        "iters_per_sec": round(iterations / train_s, 1),
        "train_cpu_seconds": round(train_cpu, 4),
        "iters_per_cpu_sec": round(iterations / max(train_cpu, 1e-9), 1),
        "test_mae": float(f"{mean_abs_error(pred, y_test):.6g}"),
        "predict_per_sec": round(len(y_test) / predict_s, 1),
    }
