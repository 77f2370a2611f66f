"""Model files: a versioned ``.npz`` archive, written atomically.

Layout (format ``xcsf-model``, version 1): ``header`` holds a JSON document with the format name,
version, the constructor parameters, the fitted dimensions, ``n_iter_`` and the random generator's
state (so training can continue bit for bit); every population array is stored under
``pop_<field>`` and the condition normalisation under ``condition_low`` / ``condition_scale``.
Saving writes a temporary file beside the target and renames it over the target, so a crash
never leaves a half-written model. Loading checks everything and names what is wrong.

A checkpoint (:mod:`xcsf.checkpoint`) is a model file with two more things: a ``checkpoint`` entry
in the header (the training loop's position and whatever it needs to continue) and arrays stored
under ``extra_<name>``. ``load_model`` reads a checkpoint as the model it holds.

Version history (bump ``VERSION`` when the layout changes, keep reading the old versions, and
regenerate ``tests/fixtures`` with ``tests/fixtures/make_fixture.py``):

* 1: the layout above.
"""
from __future__ import annotations

import json
import os
from pathlib import Path
from typing import TYPE_CHECKING, Optional, Tuple, Union

import numpy as np

from ._files import atomic_write
from .population import Population, in_layout

if TYPE_CHECKING:  # pragma: no cover
    from .estimator import XCSF

FORMAT = "xcsf-model"
VERSION = 1
#: Versions this library reads.
SUPPORTED_VERSIONS = (1,)
_BIT_GENERATORS = ("PCG64", "PCG64DXSM", "MT19937", "Philox", "SFC64")


class ModelFileError(ValueError):
    """A model file that is missing, truncated, corrupt, foreign or from a newer version."""


def _params_for_json(model):
    params = model.get_params()
    rs = params["random_state"]
    if isinstance(rs, np.random.Generator):
        params["random_state"] = None   # the generator's state is stored separately
    cr = params["condition_range"]
    if not isinstance(cr, str):
        params["condition_range"] = [np.asarray(v, float).tolist() for v in cr]
    return params


def save_model(model: "XCSF", path: Union[str, os.PathLike], *, extra_header: Optional[dict] = None,
               extra_arrays: Optional[dict] = None) -> None:
    """Writes ``model`` to ``path`` atomically (temporary file in the same folder, then rename).

    ``extra_header`` (JSON-able) is stored as the header's ``checkpoint`` entry and
    ``extra_arrays`` under ``extra_<name>``: what :mod:`xcsf.checkpoint` adds.
    """
    model._check_fitted()
    path = Path(path)
    header = {
        "format": FORMAT, "version": VERSION,
        "params": _params_for_json(model),
        "fitted": {"separated": bool(model.separated_), "n_features_in": int(model.n_features_in_),
                   "n_context": int(model.n_context_), "n_outputs": int(model.n_outputs_),
                   "single_output": bool(model.single_output_), "n_iter": int(model.n_iter_)},
        "rng_state": model.rng_.bit_generator.state,
        "rng_class": type(model.rng_.bit_generator).__name__,
    }
    arrays = {f"pop_{f}": getattr(model.population_, f) for f in Population._fields}
    arrays["condition_low"] = model.condition_low_
    arrays["condition_scale"] = model.condition_scale_
    if extra_header is not None:
        header["checkpoint"] = extra_header
    for name, value in (extra_arrays or {}).items():
        arrays[f"extra_{name}"] = np.asarray(value)
    arrays["header"] = np.frombuffer(json.dumps(header).encode(), dtype=np.uint8)
    directory = path.parent if str(path.parent) else Path(".")
    if not directory.is_dir():
        raise FileNotFoundError(f"cannot save model: folder {directory} does not exist")
    atomic_write(path, lambda fh: np.savez(fh, **arrays))


def load_model(path: Union[str, os.PathLike]) -> "XCSF":
    """The model stored at ``path``; ``ModelFileError`` (a ValueError) naming what is wrong with a
    truncated, corrupt, foreign or newer file, FileNotFoundError if there is none."""
    return read_model(path)[0]


def read_model(path: Union[str, os.PathLike]) -> Tuple["XCSF", dict, dict]:
    """``(model, header, extra_arrays)`` of a model file (``extra_arrays`` without the prefix)."""
    from .estimator import XCSF

    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"model file {path} does not exist")
    with open(path, "rb") as fh:
        if fh.read(4) != b"PK\x03\x04":
            raise ModelFileError(f"{path} is not an XCSF model file (not an .npz archive)")
    try:
        with np.load(path, allow_pickle=False) as archive:
            data = {name: archive[name] for name in archive.files}
    except MemoryError:
        raise ModelFileError(f"{path} is not a readable XCSF model file (corrupt sizes)") from None
    except Exception as exc:  # noqa: BLE001 - zipfile and numpy raise many kinds on a damaged file
        raise ModelFileError(f"{path} is not a readable XCSF model file (truncated or corrupt?): "
                             f"{type(exc).__name__}: {exc}") from None
    if "header" not in data:
        raise ModelFileError(f"{path} is not an XCSF model file (no header)")
    try:
        header = json.loads(np.asarray(data["header"]).tobytes().decode())
    except (UnicodeDecodeError, ValueError) as exc:
        raise ModelFileError(f"{path} has a corrupt header: {exc}") from None
    if not isinstance(header, dict):
        raise ModelFileError(f"{path} has a corrupt header (not a JSON object)")
    if header.get("format") != FORMAT:
        raise ModelFileError(f"{path} is not an XCSF model file (format {header.get('format')!r})")
    version = header.get("version")
    if isinstance(version, int) and not isinstance(version, bool) and version > VERSION:
        raise ModelFileError(f"{path} was written by a newer format version ({version}); this "
                             f"library reads versions up to {VERSION}: upgrade xcsf-arm")
    if version not in SUPPORTED_VERSIONS or isinstance(version, bool):
        raise ModelFileError(f"{path} has an unknown format version {version!r} (this library reads "
                             f"{', '.join(map(str, SUPPORTED_VERSIONS))})")
    required = [f"pop_{f}" for f in Population._fields] + ["condition_low", "condition_scale"]
    missing = [name for name in required if name not in data]
    if missing:
        raise ModelFileError(f"{path} is an XCSF model file with missing arrays: {', '.join(missing)}")
    try:
        params = dict(header["params"])
        if isinstance(params["condition_range"], list):
            params["condition_range"] = tuple(   # scalars stay scalars: get_params round-trips
                float(v) if isinstance(v, (int, float)) and not isinstance(v, bool)
                else np.asarray(v, dtype=float) for v in params["condition_range"])
        model = XCSF(**params)
        fitted = header["fitted"]
        model.separated_ = _flag(fitted["separated"], "separated")
        model.n_features_in_ = _count(fitted["n_features_in"], "n_features_in", 1)
        model.n_context_ = _count(fitted["n_context"], "n_context", 1)
        model.n_outputs_ = _count(fitted["n_outputs"], "n_outputs", 1)
        model.single_output_ = _flag(fitted["single_output"], "single_output")
        model.n_iter_ = _count(fitted["n_iter"], "n_iter", 0)
        model.condition_low_ = _float_array(data["condition_low"], "condition_low",
                                            (model.n_context_,))
        model.condition_scale_ = _float_array(data["condition_scale"], "condition_scale",
                                              (model.n_context_,))
        if not np.all(model.condition_scale_ > 0):
            raise ValueError("condition_scale must be positive")
        if header["rng_class"] not in _BIT_GENERATORS:
            raise ValueError(f"unknown random generator {header['rng_class']!r}")
        bitgen = getattr(np.random, header["rng_class"])()
        bitgen.state = header["rng_state"]
        model.rng_ = np.random.Generator(bitgen)
        pop = Population(**{f: in_layout(f, data[f"pop_{f}"]) for f in Population._fields})
        model.params_ = model._params(model.n_context_)
    except (KeyError, TypeError, ValueError, AttributeError, OverflowError) as exc:
        raise ModelFileError(f"{path} is an XCSF model file with missing or invalid content: "
                             f"{type(exc).__name__}: {exc}") from None
    _check_population(path, pop, model)
    model.population_ = pop
    extras = {name[len("extra_"):]: value for name, value in data.items() if name.startswith("extra_")}
    return model, header, extras


def _flag(v, name):
    if not isinstance(v, bool):
        raise ValueError(f"{name} must be true or false, got {v!r}")
    return v


def _count(v, name, low):
    if not isinstance(v, int) or isinstance(v, bool) or v < low:
        raise ValueError(f"{name} must be an integer >= {low}, got {v!r}")
    return v


def _float_array(a, name, shape):
    a = np.asarray(a)
    if a.dtype != np.float64 or a.shape != shape or not np.all(np.isfinite(a)):
        raise ValueError(f"{name} must be {shape} finite float64 values, got {a.dtype} {a.shape}")
    return a.copy()


def _check_population(path, pop, model):
    from .conditions import n_angles

    cap = int(model.n_max) + 3
    k, m = model.n_context_, model.n_outputs_
    p = 1 + (model.n_features_in_ if model.separated_ else k)
    expected = {"center": (cap, k), "stretch": (cap, k), "angle": (cap, n_angles(k, model.params_.kind)),
                "transform": (cap, k, k), "weights": (cap, m, p), "gain": (cap, p, p),
                "error": (cap,), "fitness": (cap,), "set_size": (cap,), "timestamp": (cap,),
                "experience": (cap,), "numerosity": (cap,), "meta": (3,)}
    for field, shape in expected.items():
        arr = getattr(pop, field)
        dtype = np.int64 if field in ("experience", "numerosity", "meta") else np.float64
        if arr.shape != shape or arr.dtype != dtype:
            raise ModelFileError(f"{path}: array {field} is {arr.dtype} {arr.shape}, expected "
                                 f"{np.dtype(dtype)} {shape}")
    n = int(pop.meta[0])
    if (not 0 <= n <= cap or np.any(pop.numerosity[:n] < 1)
            or int(pop.numerosity[:n].sum()) != int(pop.meta[1]) or int(pop.meta[1]) > model.n_max):
        raise ModelFileError(f"{path}: population counts are inconsistent")
    for field in ("center", "stretch", "angle", "transform", "weights", "gain", "error", "fitness",
                  "set_size"):
        if not np.all(np.isfinite(getattr(pop, field)[:n])):
            raise ModelFileError(f"{path}: array {field} contains NaN or infinity")
