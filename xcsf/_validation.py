"""The checks ``XCSF`` runs on what it is given: its parameters (at the start of ``fit`` and
``partial_fit``, as scikit-learn's estimators validate in ``fit``), its input arrays, the size of
the population they imply, and the entries of the state it is loaded from (a model file's header,
after :mod:`xcsf.io` has read the file; its population: :mod:`xcsf.population_checks`).

Every refusal is a ValueError (``NonNumericInputError`` is a TypeError too; ``ModelFileError`` for
loaded state) whose message names the parameter, the argument or the entry and what is wrong.
"""
from __future__ import annotations

import math
import numbers
import os
import warnings
from typing import Optional

import numpy as np

from .conditions import KINDS
from .population import COMPACTIONS, population_bytes

__all__ = ["MAX_ABS_VALUE", "MAX_INT", "COMPACTION_KINDS", "NonNumericInputError", "as_2d", "check_params",
           "check_n_iter", "check_flag", "check_every", "BIT_GENERATORS", "flag", "count",
           "float_array", "check_population_size", "physical_memory"]

COMPACTION_KINDS = tuple(COMPACTIONS)
#: Inputs and targets beyond this magnitude are refused: squares of differences (matching, RLS)
#: and errors would overflow to infinity and poison the population with NaN. Condition inputs
#: after ``condition_range``'s mapping, the range itself, and a loaded population's centres and
#: weights are bounded by it too, so that a prediction from inputs in range stays finite.
MAX_ABS_VALUE = 1e150
#: Largest value of an integer parameter: the kernels hold them in int64, with room to add.
MAX_INT = 2 ** 62


class NonNumericInputError(ValueError, TypeError):
    """Input that cannot be read as numbers (a ValueError, and a TypeError as numpy raises)."""


def _refuse(name, value, what):
    raise ValueError(f"{name}={value!r} is invalid: {what}")


def _real(v) -> bool:
    return isinstance(v, numbers.Real) and not isinstance(v, bool) and math.isfinite(v)


def _integer(v) -> bool:
    return isinstance(v, numbers.Integral) and not isinstance(v, bool)


def check_n_iter(value, name: str = "n_iter") -> None:
    """``value`` is None or an integer >= 1."""
    if value is not None and not (_integer(value) and value >= 1):
        _refuse(name, value, "must be None or an integer >= 1")


def check_every(value, name: str) -> None:
    """``value`` is an integer >= 1 (an interval in iterations)."""
    if not (_integer(value) and value >= 1):
        _refuse(name, value, "must be an integer >= 1")


def check_flag(value, name: str) -> None:
    if not isinstance(value, (bool, np.bool_)):
        _refuse(name, value, "must be True or False")


#: name -> (test of the value, what a valid value is), in the constructor's order.
_RULES = {
    "n_max": (lambda v: _integer(v) and 1 <= v <= MAX_INT, "must be an integer >= 1 (at most 2**62)"),
    "beta": (lambda v: _real(v) and 0 < v <= 1, "must be in (0, 1]"),
    "alpha": (lambda v: _real(v) and 0 < v <= 1, "must be in (0, 1]"),
    "nu": (lambda v: _real(v) and v > 0, "must be > 0"),
    "eps0": (lambda v: _real(v) and v > 0, "must be > 0"),
    "theta_ga": (lambda v: _real(v) and v >= 0, "must be >= 0"),
    "tau": (lambda v: _real(v) and 0 < v <= 1, "must be in (0, 1]"),
    "chi": (lambda v: _real(v) and 0 <= v <= 1, "must be in [0, 1]"),
    "mu": (lambda v: v is None or (_real(v) and 0 <= v <= 1), "must be None or in [0, 1]"),
    "theta_del": (lambda v: _real(v) and v >= 0, "must be >= 0"),
    "delta": (lambda v: _real(v) and 0 <= v <= 1, "must be in [0, 1]"),
    "theta_sub": (lambda v: _real(v) and v >= 0, "must be >= 0"),
    "subsumption": (lambda v: isinstance(v, (bool, np.bool_)), "must be True or False"),
    "r0": (lambda v: _real(v) and v > 0, "must be > 0"),
    "rls_delta": (lambda v: _real(v) and v > 0, "must be > 0"),
    "rls_lambda": (lambda v: _real(v) and 0 < v <= 1, "must be in (0, 1]"),
    "x0": (lambda v: _real(v) and abs(v) <= MAX_ABS_VALUE,
           f"must be a finite number with |x0| <= {MAX_ABS_VALUE:g}"),
    "init_fitness": (lambda v: _real(v) and 0 < v <= 1, "must be in (0, 1] (a relative accuracy)"),
    "fitness_reduction": (lambda v: _real(v) and 0 < v <= 1, "must be in (0, 1]"),
    "angle_step": (lambda v: _real(v) and v >= 0, "must be >= 0"),
    "condition": (lambda v: isinstance(v, str) and v in KINDS, f"must be one of {sorted(KINDS)}"),
    "compaction_iteration": (lambda v: v is None or (_integer(v) and 0 <= v <= MAX_INT),
                             "must be None or an integer >= 0 (at most 2**62)"),
    "compaction": (lambda v: isinstance(v, str) and v in COMPACTION_KINDS,
                   f"must be one of {COMPACTION_KINDS}"),
    "n_closest": (lambda v: _integer(v) and 1 <= v <= MAX_INT, "must be an integer >= 1 (at most 2**62)"),
    "random_state": (lambda v: v is None or isinstance(v, np.random.Generator) or (_integer(v) and v >= 0),
                     "must be None, a non-negative int or a numpy Generator"),
}


def check_params(params: dict) -> None:
    """Raises ValueError naming the first of ``params`` (an ``XCSF``'s ``get_params()``) that is
    out of range; unknown names are left to the caller."""
    for name, (ok, what) in _RULES.items():
        if name in params and not ok(params[name]):
            _refuse(name, params[name], what)
    if "condition_range" in params:
        _check_condition_range(params["condition_range"])
    if "n_iter" in params:
        check_n_iter(params["n_iter"])
    if "progress" in params:
        check_flag(params["progress"], "progress")


def _check_condition_range(cr) -> None:
    if isinstance(cr, str) and cr == "data":
        return
    try:
        low, high = (np.asarray(v, dtype=float) for v in cr)
    except (TypeError, ValueError):
        raise ValueError(f"condition_range={cr!r} is invalid: must be 'data' or a (low, high) "
                         "pair") from None
    if not (np.all(np.isfinite(low)) and np.all(np.isfinite(high)) and np.all(high > low)):
        _refuse("condition_range", cr, "needs finite bounds with high > low")
    if not (np.all(np.abs(low) <= MAX_ABS_VALUE) and np.all(np.abs(high) <= MAX_ABS_VALUE)):
        _refuse("condition_range", cr, f"needs bounds with |value| <= {MAX_ABS_VALUE:g}, as inputs have")


# ------------------------------------------------------------------------------ input arrays
def as_2d(name: str, a, n_cols: Optional[int] = None, allow_1d: bool = False) -> np.ndarray:
    """A finite float64 2-D array, or a ValueError that names ``name`` and the problem.

    ``allow_1d``: a 1-D array is one column (targets); otherwise 1-D input is refused, as
    scikit-learn does (a single feature and a single sample would be ambiguous).
    """
    if a is None:
        if name == "y":
            raise ValueError("XCSF requires y to be passed, but the target y is None")
        raise ValueError(f"{name} is required")
    if _is_sparse(a):
        raise ValueError(f"{name} is a sparse matrix: sparse input is not supported, pass a dense "
                         f"array ({name}.toarray())")
    try:
        raw = np.asarray(a)
    except (TypeError, ValueError) as exc:   # ragged nested lists
        raise NonNumericInputError(f"{name} must be a numeric array: {exc}") from None
    if np.iscomplexobj(raw):
        raise ValueError(f"{name} has complex values: Complex data not supported")
    try:
        arr = raw.astype(np.float64)
    except (TypeError, ValueError) as exc:
        raise NonNumericInputError(f"{name} must be numeric: {exc}") from None
    if arr.ndim == 1 and allow_1d:
        arr = arr.reshape(-1, 1)
    if arr.ndim != 2:
        if arr.ndim < 2 and not allow_1d:
            raise ValueError(f"{name} must be a 2-D array (n_samples, n_features), got a {arr.ndim}-D "
                             f"array of shape {arr.shape}: Reshape your data either using "
                             f"{name}.reshape(-1, 1) if it has a single feature or "
                             f"{name}.reshape(1, -1) if it is a single sample")
        allowed = "a 1-D or 2-D array" if allow_1d else "a 2-D array (n_samples, n_features)"
        raise ValueError(f"{name} must be {allowed}, got a {arr.ndim}-D array of shape {arr.shape}")
    if arr.shape[0] == 0:
        raise ValueError(f"{name} is empty: 0 sample(s) (shape={arr.shape}) while a minimum of 1 "
                         "is required.")
    if arr.shape[1] == 0:
        raise ValueError(f"{name} has 0 feature(s) (shape={arr.shape}) while a minimum of 1 is "
                         "required.")
    magnitude = np.abs(arr)
    if not np.all(magnitude <= MAX_ABS_VALUE):   # False for NaN too: one pass for both checks
        if not np.all(np.isfinite(arr)):
            bad = np.argwhere(~np.isfinite(arr))[0]
            raise ValueError(f"{name} contains NaN or infinity (first at row {bad[0]}, column {bad[1]})")
        bad = np.argwhere(magnitude > MAX_ABS_VALUE)[0]
        raise ValueError(f"{name} has a value too large for XCSF's arithmetic ({arr[bad[0], bad[1]]:g} at "
                         f"row {bad[0]}, column {bad[1]}; the limit is |value| <= {MAX_ABS_VALUE:g}): "
                         "scale the data")
    if n_cols is not None and arr.shape[1] != n_cols:
        raise ValueError(f"{name} has {arr.shape[1]} features, but XCSF is expecting {n_cols} "
                         f"features as input (called with {arr.shape[1]} features, but the model "
                         f"was fitted with {n_cols})")
    return np.ascontiguousarray(arr)


def _is_sparse(a) -> bool:
    try:
        from scipy import sparse
    except ImportError:  # pragma: no cover - scipy comes with scikit-learn
        return False
    return sparse.issparse(a)


# ------------------------------------------------------------------------------ population size
def physical_memory() -> Optional[int]:
    """This machine's memory in bytes (None where the system does not say)."""
    try:
        return os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    except (AttributeError, ValueError, OSError):   # pragma: no cover - not on Linux or macOS
        return None


def check_population_size(n_max: int, k: int, n_ang: int, m: int, p: int, what: str) -> None:
    """Refuses a population larger than this machine's memory, before it is allocated.

    Every row holds ``2k + k(k-1)/2 + k^2`` condition floats (rotating ellipsoids; ``2k + k^2``
    for the other kinds), ``m p`` weights and a ``p x p`` gain matrix, so the width of the input
    sets the limit together with ``n_max``: at the default ``n_max=6400`` about 43 GiB at 600
    columns of classic XCSF.

    Parameters
    ----------
    n_max, k, n_ang, m, p : int
        The population's size and dimensions (``population.layout``).
    what : str
        What the message calls it.

    Raises
    ------
    ValueError
        Naming the size needed, the memory there is, and what to lower.
    """
    need, have = population_bytes(n_max, k, n_ang, m, p), physical_memory()
    if have is not None and need > have:
        per_row = (2 * k + n_ang + k * k, m * p, p * p)
        raise ValueError(
            f"{what} would need {need / 2 ** 30:.1f} GiB ({n_max + 3} rows of {per_row[0]} condition, "
            f"{per_row[1]} weight and {per_row[2]} gain floats for k={k}, p={p}), more than this "
            f"machine's {have / 2 ** 30:.1f} GiB of memory: lower n_max, give fewer input columns, or "
            "use condition='axis_ellipsoid' (no rotation angles)")


# ------------------------------------------------------------------------------ loaded state
#: The bit generators a model file may name (``rng_class``).
BIT_GENERATORS = ("PCG64", "PCG64DXSM", "MT19937", "Philox", "SFC64")


def flag(v, name):
    """``v`` if it is a JSON boolean, else ValueError naming the entry."""
    if not isinstance(v, bool):
        raise ValueError(f"{name} must be true or false, got {v!r}")
    return v


def count(v, name, low):
    """``v`` if it is an integer >= ``low``, else ValueError naming the entry."""
    if not isinstance(v, int) or isinstance(v, bool) or v < low:
        raise ValueError(f"{name} must be an integer >= {low}, got {v!r}")
    return v


def float_array(a, name, shape):
    """A copy of ``a`` if it is finite float64 of ``shape``, else ValueError naming the array."""
    a = np.asarray(a)
    if a.dtype != np.float64 or a.shape != shape or not np.all(np.isfinite(a)):
        raise ValueError(f"{name} must be {shape} finite float64 values, got {a.dtype} {a.shape}")
    return a.copy()


class ConditionRangeWarning(UserWarning):
    """Condition inputs outside ``condition_range``: the conditions cover [0, 1] after the
    mapping, so such inputs are matched only by the closest classifiers, and accuracy suffers."""


#: How far (in normalised units) a condition input may lie outside [0, 1] before ``fit`` and
#: ``partial_fit`` warn (round-off of a mapping such as the arm's posture normalisation).
RANGE_TOLERANCE = 1e-6


def check_condition_range(cond: np.ndarray, low: np.ndarray, scale: np.ndarray, name: str) -> None:
    """``ConditionRangeWarning`` naming the first input column whose values, mapped by
    ``condition_range`` (``(x - low) / scale``: ``cond``), lie outside [0, 1] by more than
    ``RANGE_TOLERANCE``; ValueError for one mapped beyond ``MAX_ABS_VALUE``."""
    if cond.size == 0:
        return
    lo, hi = cond.min(axis=0), cond.max(axis=0)
    far = np.flatnonzero(~((np.abs(lo) <= MAX_ABS_VALUE) & (np.abs(hi) <= MAX_ABS_VALUE)))
    if far.size:
        j = int(far[0])
        raise ValueError(f"{name} column {j} lies beyond |value| <= {MAX_ABS_VALUE:g} once mapped "
                         f"by condition_range [{low[j]:.4g}, {low[j] + scale[j]:.4g}] (the conditions' "
                         "arithmetic would overflow): widen condition_range or rescale the input")
    bad = np.flatnonzero((lo < -RANGE_TOLERANCE) | (hi > 1.0 + RANGE_TOLERANCE))
    if bad.size:
        j = int(bad[0])
        raw_lo, raw_hi = lo[j] * scale[j] + low[j], hi[j] * scale[j] + low[j]
        warnings.warn(
            f"{name} column {j} has values in [{raw_lo:.4g}, {raw_hi:.4g}], outside condition_range "
            f"[{low[j]:.4g}, {low[j] + scale[j]:.4g}] ({bad.size} of {cond.shape[1]} columns out of "
            "range): conditions cover that range only, so accuracy suffers; set "
            "condition_range='data' or to the inputs' (low, high)", ConditionRangeWarning, stacklevel=4)
