"""The three test functions of Butz & Herbort (2008), section 3 (SPEC section 2).

Condition (context) inputs ``x`` lie in [0, 1]^n, prediction inputs ``y`` in [0, 1]^2, and each
function has ``m`` outputs, ``j = 1..m``:

* ``f1``: ``a * (b * x_1 + y_1 + j * y_2)``         (only the first context dimension matters)
* ``f2``: ``a * (b * sum_i x_i + y_1 + j * y_2)``   (all context dimensions, obliquely)
* ``f3``: ``a * (sin(b * x_j) + y_1 + j * y_2)``    (output ``j`` depends on context dimension ``j``,
  so ``m <= n``)

All three are vectorised: ``x`` is ``(N, n)``, ``y`` is ``(N, 2)`` and the result is ``(N, m)``.
:func:`sample` draws uniform inputs and their targets for one learning stretch or a test set.
"""
from __future__ import annotations

import numbers

import numpy as np

__all__ = ["f1", "f2", "f3", "FUNCTIONS", "sample", "N_PREDICTION_INPUTS"]

N_PREDICTION_INPUTS = 2


def _check_int(name, v, low):
    if not isinstance(v, numbers.Integral) or isinstance(v, bool) or v < low:
        raise ValueError(f"{name}={v!r} is invalid: must be an integer >= {low}")
    return int(v)


def _check_real(name, v):
    if not isinstance(v, numbers.Real) or isinstance(v, bool) or not np.isfinite(v):
        raise ValueError(f"{name}={v!r} is invalid: must be a finite number")
    return float(v)


def _check(x, y, m, a, b):
    """Validated float arrays ``x`` (N, n) and ``y`` (N, 2) and the scalars, or a ValueError."""
    m = _check_int("m", m, 1)
    a = _check_real("a", a)
    b = _check_real("b", b)
    arrays = []
    for name, arr in (("x", x), ("y", y)):
        try:
            arr = np.asarray(arr, dtype=np.float64)
        except (TypeError, ValueError) as exc:
            raise ValueError(f"{name} must be numeric: {exc}") from None
        if arr.ndim != 2:
            raise ValueError(f"{name} must be a 2-D array (samples, dimensions), got shape {arr.shape}")
        if not np.all(np.isfinite(arr)):
            raise ValueError(f"{name} contains NaN or infinity")
        arrays.append(arr)
    x, y = arrays
    if x.shape[1] < 1:
        raise ValueError("x has 0 condition dimensions (need n >= 1)")
    if y.shape[1] != N_PREDICTION_INPUTS:
        raise ValueError(f"y must have {N_PREDICTION_INPUTS} columns (y1, y2), got {y.shape[1]}")
    if x.shape[0] != y.shape[0]:
        raise ValueError(f"x has {x.shape[0]} rows but y has {y.shape[0]}")
    return x, y, m, a, b


def _linear_part(y, m):
    """``y_1 + j * y_2`` for ``j = 1..m``: shape (N, m)."""
    j = np.arange(1, m + 1, dtype=np.float64)
    return y[:, :1] + y[:, 1:2] * j


def f1(x, y, m, a=1.0, b=1.0):
    """``a * (b * x_1 + y_1 + j * y_2)``, ``j = 1..m``; returns (N, m)."""
    x, y, m, a, b = _check(x, y, m, a, b)
    return a * (b * x[:, :1] + _linear_part(y, m))


def f2(x, y, m, a=1.0, b=1.0):
    """``a * (b * sum_i x_i + y_1 + j * y_2)``, ``j = 1..m``; returns (N, m)."""
    x, y, m, a, b = _check(x, y, m, a, b)
    return a * (b * x.sum(axis=1, keepdims=True) + _linear_part(y, m))


def f3(x, y, m, a=1.0, b=1.0):
    """``a * (sin(b * x_j) + y_1 + j * y_2)``, ``j = 1..m`` (needs ``m <= n``); returns (N, m)."""
    x, y, m, a, b = _check(x, y, m, a, b)
    if m > x.shape[1]:
        raise ValueError(f"f3 needs m <= n (output j uses condition dimension x_j), "
                         f"got m={m} with n={x.shape[1]}")
    return a * (np.sin(b * x[:, :m]) + _linear_part(y, m))


FUNCTIONS = {"f1": f1, "f2": f2, "f3": f3}


def get_function(function):
    """The function for a name in :data:`FUNCTIONS` (or a callable, returned as is)."""
    if callable(function):
        return function
    try:
        return FUNCTIONS[function]
    except (KeyError, TypeError):
        raise ValueError(f"unknown function {function!r}: choose one of {sorted(FUNCTIONS)}") from None


def sample(function, n, k, m, a=1.0, b=1.0, rng=None):
    """``n`` uniform samples of ``function`` with ``k`` condition dimensions and ``m`` outputs.

    Returns ``(context, pred_input, target)``: ``context`` (n, k) in [0, 1]^k (the condition
    input), ``pred_input`` (n, 2) in [0, 1]^2 and ``target`` (n, m). ``rng`` is a numpy Generator
    or a seed; the context is drawn first, then the prediction input.
    """
    f = get_function(function)
    n = _check_int("n", n, 1)
    k = _check_int("k", k, 1)
    m = _check_int("m", m, 1)
    if f is f3 and m > k:
        raise ValueError(f"f3 needs m <= n (output j uses condition dimension x_j), got m={m} with n={k}")
    rng = np.random.default_rng(rng)
    context = rng.random((n, k))
    pred_input = rng.random((n, N_PREDICTION_INPUTS))
    return context, pred_input, f(context, pred_input, m, a, b)
