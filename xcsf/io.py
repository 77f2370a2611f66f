"""Model files: a versioned ``.npz`` archive, written atomically.

Layout (format ``xcsf-model``, version 1): ``header`` holds a JSON document with the format name,
version, the constructor parameters, the fitted dimensions, ``n_iter_`` and the random generator's
state (so training can continue bit for bit); every population array is stored under
``pop_<field>`` and the condition normalisation under ``condition_low`` / ``condition_scale``.
Saving writes a temporary file beside the target and renames it over the target, so a crash
never leaves a half-written model. Loading checks everything and names what is wrong.
"""
from __future__ import annotations

import json
import os
import tempfile
import zipfile
from pathlib import Path

import numpy as np

from .population import Params, Population

FORMAT = "xcsf-model"
VERSION = 1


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


def save_model(model, path):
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
    arrays["header"] = np.frombuffer(json.dumps(header).encode(), dtype=np.uint8)
    directory = path.parent if str(path.parent) else Path(".")
    if not directory.is_dir():
        raise FileNotFoundError(f"cannot save model: folder {directory} does not exist")
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=directory)
    try:
        with os.fdopen(fd, "wb") as fh:
            np.savez(fh, **arrays)
            fh.flush()
            os.fsync(fh.fileno())
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)   # mkstemp makes it private; a model file is an ordinary file
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def load_model(path):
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
    except (zipfile.BadZipFile, OSError, ValueError, EOFError) as exc:
        raise ModelFileError(f"{path} is not a readable XCSF model file (truncated or corrupt?): "
                             f"{exc}") from None
    if "header" not in data:
        raise ModelFileError(f"{path} is not an XCSF model file (no header)")
    try:
        header = json.loads(data["header"].tobytes().decode())
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise ModelFileError(f"{path} has a corrupt header: {exc}") from None
    if not isinstance(header, dict) or header.get("format") != FORMAT:
        raise ModelFileError(f"{path} is not an XCSF model file (format {header.get('format')!r})"
                             if isinstance(header, dict) else f"{path} has a corrupt header")
    version = header.get("version")
    if not isinstance(version, int) or version > VERSION:
        raise ModelFileError(f"{path} was written by a newer format version ({version!r}); this "
                             f"library reads versions up to {VERSION}: upgrade xcsf-arm")
    try:
        params = dict(header["params"])
        if isinstance(params["condition_range"], list):
            params["condition_range"] = tuple(np.asarray(v) for v in params["condition_range"])
        model = XCSF(**params)
        fitted = header["fitted"]
        model.separated_ = bool(fitted["separated"])
        model.n_features_in_ = int(fitted["n_features_in"])
        model.n_context_ = int(fitted["n_context"])
        model.n_outputs_ = int(fitted["n_outputs"])
        model.single_output_ = bool(fitted["single_output"])
        model.n_iter_ = int(fitted["n_iter"])
        model.condition_low_ = np.asarray(data["condition_low"], float)
        model.condition_scale_ = np.asarray(data["condition_scale"], float)
        bitgen = getattr(np.random, header["rng_class"])()
        bitgen.state = header["rng_state"]
        model.rng_ = np.random.Generator(bitgen)
        pop = Population(**{f: np.ascontiguousarray(data[f"pop_{f}"]) for f in Population._fields})
        model.params_ = model._params(model.n_context_)
    except (KeyError, TypeError, ValueError, AttributeError) as exc:
        raise ModelFileError(f"{path} is an XCSF model file with missing or invalid content: "
                             f"{exc!r}") from None
    _check_population(path, pop, model)
    model.population_ = pop
    return model


def _check_population(path, pop, model):
    cap = pop.center.shape[0]
    k, m = model.n_context_, model.n_outputs_
    p = 1 + (model.n_features_in_ if model.separated_ else k)
    expected = {"center": (cap, k), "stretch": (cap, k), "transform": (cap, k, k),
                "weights": (cap, m, p), "gain": (cap, p, p), "meta": (3,)}
    for field, shape in expected.items():
        if getattr(pop, field).shape != shape:
            raise ModelFileError(f"{path}: array {field} has shape {getattr(pop, field).shape}, "
                                 f"expected {shape}")
    n = int(pop.meta[0])
    if not 0 <= n <= cap or int(pop.numerosity[:n].sum()) != int(pop.meta[1]):
        raise ModelFileError(f"{path}: population counts are inconsistent")
    for field in ("center", "stretch", "weights", "gain", "error", "fitness"):
        if not np.all(np.isfinite(getattr(pop, field)[:n])):
            raise ModelFileError(f"{path}: array {field} contains NaN or infinity")
