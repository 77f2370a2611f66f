"""The model file format: a versioned ``.npz`` archive of a JSON header and named arrays.

This module knows the file, not the estimator: what a model's header entries and arrays mean is
``XCSF``'s business (``XCSF._to_file_state`` / ``XCSF._from_file_state``); here they are written
atomically and read back with every check a file needs before anyone interprets it.

Layout (format ``xcsf-model``, version 1): the array ``header`` holds a UTF-8 JSON object that
begins with ``format`` and ``version``, followed by the model's entries (``params``: the
constructor parameters, ``fitted``: the fitted dimensions and ``n_iter_``, ``rng_state`` and
``rng_class``: the random generator, so training can continue bit for bit; optionally ``run``: run
options that differ from their defaults). Every population array is stored under
``pop_<field>`` and the condition normalisation under ``condition_low`` / ``condition_scale``.
Saving writes a temporary file beside the target and renames it over the target
(:func:`xcsf._files.atomic_write`), so a crash never leaves a half-written model.

A checkpoint (:mod:`xcsf.checkpoint`) is a model file with two more things: a ``checkpoint`` entry
in the header (the training loop's position and whatever it needs to continue) and arrays stored
under ``extra_<name>``. Reading a checkpoint as a model ignores both.

Version history (bump ``VERSION`` when the layout changes, keep reading the old versions, and
regenerate ``tests/fixtures`` with ``tests/fixtures/make_fixture.py``):

* 1: the layout above. Two optional header entries were added later within version 1 (readers
  of version 1 that predate them ignore them; files without them still load): ``digest``, a
  SHA-256 of the rest of the header and of every array (``read_model_file`` refuses a file whose
  contents do not match it: edited or damaged), and ``metadata``, a JSON object the model's owner
  stores with it (the arm keeps its joint scale and training record there, so a model is one file).
"""
from __future__ import annotations

import hashlib
import json
import os
from pathlib import Path
from typing import Dict, NamedTuple, Optional, Union

import numpy as np

from ._files import atomic_write
from .population import Population

__all__ = ["FORMAT", "VERSION", "SUPPORTED_VERSIONS", "MODEL_ARRAYS", "ModelFileError", "ModelFile",
           "write_model_file", "read_model_file", "content_digest", "record_problem"]

FORMAT = "xcsf-model"
VERSION = 1
#: Versions this library reads.
SUPPORTED_VERSIONS = (1,)
#: The arrays every model file holds (version 1).
MODEL_ARRAYS = tuple(f"pop_{f}" for f in Population._fields) + ("condition_low", "condition_scale")
EXTRA_PREFIX = "extra_"

PathLike = Union[str, os.PathLike]


class ModelFileError(ValueError):
    """A model file that is missing, truncated, corrupt, foreign or from a newer version."""


class ModelFile(NamedTuple):
    """What a model file holds, as ``read_model_file`` returns it.

    ``header``: the whole JSON header (``format``, ``version``, the model's entries and, in a
    checkpoint, ``checkpoint``); ``arrays``: the model's arrays (``MODEL_ARRAYS``, and any other
    array that is neither the header nor an extra); ``extras``: a checkpoint's ``extra_<name>``
    arrays, by ``name``; ``path``: the file (for messages that name it).
    """
    header: dict
    arrays: Dict[str, np.ndarray]
    extras: Dict[str, np.ndarray]
    path: Path


def record_problem(entry, fmt: str, newest: int, what: str) -> Optional[str]:
    """What is wrong with a versioned JSON record ``{"format": fmt, "version": v, ...}`` that this
    library reads up to version ``newest`` (``what``: how messages call it, e.g. "a checkpoint"),
    as words that follow a file's name; None if nothing is."""
    if not isinstance(entry, dict) or entry.get("format") != fmt:
        return f"is not {what}"
    version = entry.get("version")
    if not isinstance(version, int) or isinstance(version, bool) or version > newest:
        age = "a newer" if isinstance(version, int) and not isinstance(version, bool) else "an unknown"
        return f"is {what} of {age} version ({version!r}); this library reads versions up to {newest}"
    return None


def content_digest(header: dict, arrays: Dict[str, np.ndarray]) -> str:
    """SHA-256 (hex) of a header (without its ``digest`` entry, as canonical JSON) and of every
    array's name, dtype, shape and bytes: what the header's ``digest`` entry holds."""
    h = hashlib.sha256()
    rest = {k: v for k, v in header.items() if k != "digest"}
    h.update(json.dumps(rest, sort_keys=True, separators=(",", ":")).encode())
    for name in sorted(arrays):
        a = np.ascontiguousarray(arrays[name])
        h.update(f"\0{name}\0{a.dtype.str}\0{a.shape}\0".encode())
        h.update(a.tobytes())
    return h.hexdigest()


def write_model_file(path: PathLike, header: dict, arrays: Dict[str, np.ndarray], *,
                     checkpoint: Optional[dict] = None,
                     extras: Optional[Dict[str, np.ndarray]] = None,
                     metadata: Optional[dict] = None) -> None:
    """Writes a model file atomically: ``header`` (a model's JSON-able entries, after ``format``
    and ``version``) and ``arrays`` (every name of ``MODEL_ARRAYS``); ``checkpoint`` (JSON-able)
    becomes the header's ``checkpoint`` entry, ``metadata`` (a JSON-able dict) its ``metadata``
    entry, and ``extras`` are stored as ``extra_<name>``. The header's ``digest`` covers it all."""
    path = Path(path)
    missing = [name for name in MODEL_ARRAYS if name not in arrays]
    if missing:
        raise ValueError(f"a model file needs the arrays {', '.join(missing)}")
    if metadata is not None and not isinstance(metadata, dict):
        raise TypeError(f"metadata must be a dict of JSON values, got {type(metadata).__name__}")
    full = {"format": FORMAT, "version": VERSION, **header}
    if checkpoint is not None:
        full["checkpoint"] = checkpoint
    if metadata is not None:
        full["metadata"] = metadata
    # the header as the reader will see it (JSON round trip), so the digest is computed on the same
    full = json.loads(json.dumps(full))
    stored = {name: np.asarray(value) for name, value in arrays.items()}
    for name, value in (extras or {}).items():
        stored[EXTRA_PREFIX + name] = np.asarray(value)
    full["digest"] = content_digest(full, stored)
    stored["header"] = np.frombuffer(json.dumps(full).encode(), dtype=np.uint8)
    atomic_write(path, lambda fh: np.savez(fh, **stored))


def read_model_file(path: PathLike) -> ModelFile:
    """The header and arrays of the model file at ``path``.

    FileNotFoundError if there is none; ``ModelFileError`` (a ValueError) naming the file and what
    is wrong if it is not an ``.npz`` archive, is truncated or corrupt, has no or a corrupt header,
    is of another format or of a newer or unknown version, or lacks one of ``MODEL_ARRAYS``.
    Arrays are read without pickle (object arrays are refused).
    """
    path = Path(path)
    if path.is_dir():
        raise IsADirectoryError(f"model file {path} is a folder, not a file")
    if not path.exists():
        raise FileNotFoundError(f"model file {path} does not exist")
    if not path.is_file():
        raise ModelFileError(f"{path} is not a regular file (a device, pipe or socket)")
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
        header = json.loads(np.asarray(data.pop("header")).tobytes().decode())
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
    if "digest" in header:
        if header["digest"] != content_digest(header, data):
            raise ModelFileError(f"{path} does not match its digest: the file was edited or damaged "
                                 "after it was written")
    if "metadata" in header and not isinstance(header["metadata"], dict):
        raise ModelFileError(f"{path} has a corrupt header (metadata is not a JSON object)")
    missing = [name for name in MODEL_ARRAYS if name not in data]
    if missing:
        raise ModelFileError(f"{path} is an XCSF model file with missing arrays: {', '.join(missing)}")
    extras = {name[len(EXTRA_PREFIX):]: data.pop(name) for name in list(data)
              if name.startswith(EXTRA_PREFIX)}
    return ModelFile(header, data, extras, path)
