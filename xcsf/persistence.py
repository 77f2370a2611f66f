"""An ``XCSF`` model as the entries and arrays of a model file (:mod:`xcsf.io`), and back.

``file_state`` is what ``save`` and the checkpoints write: the learning parameters, the fitted
dimensions, the generator state and the run options that differ from their defaults (header),
the population arrays and the condition normalisation (arrays). ``from_file_state`` reads them
back and checks every entry and array (:mod:`xcsf.population_checks` for the population) before
the model exists. ``file_layout`` tells :func:`xcsf.io.read_model_file` the dtype and shape of
every array from the header alone, so a member of another size is refused before its data is read.
"""
from __future__ import annotations

from typing import Dict, Tuple

import numpy as np

from ._files import jsonable
from ._validation import BIT_GENERATORS, MAX_ABS_VALUE, check_population_size, count, flag, float_array
from .conditions import KINDS, n_angles
from .io import Layout, ModelFile, ModelFileError
from .population import Population, in_layout, layout
from .population_checks import MAX_ITERATIONS, check_population
from .retune import apply_params, remember_fitted_params

__all__ = ["RUN_OPTIONS", "file_state", "from_file_state", "file_layout"]

#: The run options among the constructor parameters, with their defaults: how long ``fit`` learns
#: and how it reports, not what is learned (``fit`` takes each as a keyword override too).
RUN_OPTIONS = {"n_iter": None, "progress": False}
_ERRORS = (KeyError, TypeError, ValueError, AttributeError, OverflowError)


def file_state(model, where: str) -> Tuple[dict, Dict[str, np.ndarray]]:
    """The fitted ``model`` as a model file's header entries and arrays, after the checks a
    reader makes (``where`` begins their messages, e.g. ``"cannot save m.npz"``): so no file is
    written that would not load."""
    model._check_fitted()
    try:
        apply_params(model)
    except ValueError as exc:
        raise ValueError(f"{where}: {exc}") from None
    check_population(where, model.population_, model)
    header = {
        "params": model._learning_params(),
        "fitted": {"separated": bool(model.separated_), "n_features_in": int(model.n_features_in_),
                   "n_context": int(model.n_context_), "n_outputs": int(model.n_outputs_),
                   "single_output": bool(model.single_output_), "n_iter": int(model.n_iter_)},
        "rng_state": model.rng_.bit_generator.state,
        "rng_class": type(model.rng_.bit_generator).__name__,
    }
    run = {k: getattr(model, k) for k, default in RUN_OPTIONS.items() if getattr(model, k) != default}
    if run:
        header["run"] = jsonable(run)
    arrays = {f"pop_{f}": getattr(model.population_, f) for f in Population._fields}
    arrays["condition_low"] = model.condition_low_
    arrays["condition_scale"] = model.condition_scale_
    return header, arrays


def file_layout(header: dict) -> Layout:
    """Every array's dtype and shape as ``header`` implies them (``n_max``, ``condition`` and the
    fitted dimensions), for :func:`xcsf.io.read_model_file` to check before it reads any data;
    extra arrays (checkpoints) hold at most ``n_iter`` floats (errors of iterations run).

    Raises
    ------
    ModelFileError
        If those header entries are missing or invalid, or the population would not fit in memory.
    """
    try:
        params, fitted = header["params"], header["fitted"]
        n_max = count(params["n_max"], "n_max", 1)
        kind = KINDS[params["condition"]]
        k = count(fitted["n_context"], "n_context", 1)
        m = count(fitted["n_outputs"], "n_outputs", 1)
        p = 1 + (count(fitted["n_features_in"], "n_features_in", 1)
                 if flag(fitted["separated"], "separated") else k)
        n_iter = count(fitted["n_iter"], "n_iter", 0)
        check_population_size(n_max, k, n_angles(k, kind), m, p, "the population")
    except _ERRORS as exc:
        raise ModelFileError(f"is an XCSF model file with missing or invalid content: "
                             f"{type(exc).__name__}: {exc}") from None
    members = {f"pop_{f}": spec for f, spec in layout(n_max, k, n_angles(k, kind), m, p).items()}
    members["condition_low"] = members["condition_scale"] = (np.dtype(np.float64), (k,))
    return Layout(members, min(n_iter, MAX_ITERATIONS))


def from_file_state(cls, file: ModelFile):
    """The model of class ``cls`` whose state ``file`` holds (``file_state`` read back), after
    checking every entry and array; ``ModelFileError`` naming ``file.path`` and the problem."""
    header, data, path = file.header, file.arrays, file.path
    try:
        params = dict(header["params"])
        params.setdefault("compaction", "closest")   # older files knew only the literal kind
        if isinstance(params["condition_range"], list):
            params["condition_range"] = tuple(   # scalars stay scalars: get_params round-trips
                float(v) if isinstance(v, (int, float)) and not isinstance(v, bool)
                else np.asarray(v, dtype=float) for v in params["condition_range"])
        run = header.get("run", {})
        if not isinstance(run, dict) or not set(run) <= set(RUN_OPTIONS):
            raise ValueError(f"run must be an object with entries of {sorted(RUN_OPTIONS)}")
        model = cls(**params, **run)
        model._validate_params()
        fitted = header["fitted"]
        model.separated_ = flag(fitted["separated"], "separated")
        model.n_features_in_ = count(fitted["n_features_in"], "n_features_in", 1)
        model.n_context_ = count(fitted["n_context"], "n_context", 1)
        model.n_outputs_ = count(fitted["n_outputs"], "n_outputs", 1)
        model.single_output_ = flag(fitted["single_output"], "single_output")
        model.n_iter_ = count(fitted["n_iter"], "n_iter", 0)
        k = model.n_context_
        model.condition_low_ = float_array(data["condition_low"], "condition_low", (k,))
        model.condition_scale_ = float_array(data["condition_scale"], "condition_scale", (k,))
        check_normalisation(model.condition_low_, model.condition_scale_)
        if header["rng_class"] not in BIT_GENERATORS:
            raise ValueError(f"unknown random generator {header['rng_class']!r}")
        bitgen = getattr(np.random, header["rng_class"])()
        bitgen.state = header["rng_state"]
        model.rng_ = np.random.Generator(bitgen)
        pop = Population(**{f: in_layout(f, data[f"pop_{f}"]) for f in Population._fields})
        model.params_ = model._params(k)
    except _ERRORS as exc:
        raise ModelFileError(f"{path} is an XCSF model file with missing or invalid content: "
                             f"{type(exc).__name__}: {exc}") from None
    check_population(str(path), pop, model)
    model.population_ = pop
    remember_fitted_params(model)
    return model


def check_normalisation(low: np.ndarray, scale: np.ndarray) -> None:
    """ValueError unless ``condition_low`` and ``condition_scale`` map a range within
    ``|value| <= MAX_ABS_VALUE`` (what ``condition_range`` may be) with a finite inverse scale."""
    with np.errstate(divide="ignore", over="ignore"):
        ok = (np.abs(low) <= MAX_ABS_VALUE) & (scale > 0) & (scale <= 2 * MAX_ABS_VALUE) & np.isfinite(1 / scale)
    if not ok.all():
        j = int(np.argmin(ok))
        raise ValueError(f"condition_low[{j}] = {low[j]!r}, condition_scale[{j}] = {scale[j]!r} do "
                         f"not map a range within |value| <= {MAX_ABS_VALUE:g} (scale > 0)")
