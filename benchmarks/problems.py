"""Benchmark problems shared by both sides of the throughput benchmark.

Imported by ``peer_xcsf.py`` (running in the PyPI-xcsf venv) and by
``ours_xcsf.py`` (running in the project venv), so it must depend on numpy
only.

Classic XCSF function-approximation setting: conditions and predictions both
see the same input ``x`` drawn uniformly from ``[0, 1]^n``.

* ``sin2``: ``y = sin(2 pi (x1 + x2))``,            n = 2, m = 1
* ``sin3``: ``y = sin(2 pi (x1 + x2 + x3))``,       n = 3, m = 1
* ``lin5``: ``y_j = sum_i (j + 1) x_i / 5 + j``,    n = 5, m = 3 (j = 0, 1, 2)

Data protocol (identical on both sides): ``make_data(problem, iterations,
seed)`` uses one ``numpy.random.default_rng(seed)`` and draws, in this order,
the training inputs ``(iterations, n)`` and then the test inputs
``(n_test, n)``.  Training presents each of the ``iterations`` fresh samples
exactly once, in order: one learning iteration per sample.
"""

from __future__ import annotations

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


# name -> (input dimension n, output dimension m, target function)
PROBLEMS = {
    "sin2": (2, 1, _sin2),
    "sin3": (3, 1, _sin3),
    "lin5": (5, _LIN5_M, _lin5),
}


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
