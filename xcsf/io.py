"""The model file format: a versioned ``.npz`` archive of a JSON header and named arrays.

This module knows the file, not the estimator: what a model's header entries and arrays mean is
``XCSF``'s business (:mod:`xcsf.persistence`); here they are written atomically and read back with
every check a file needs before anyone interprets it. Reading sizes every member before it reads
any data: the header member first (at most ``MAX_HEADER_BYTES``), then each array's ``.npy``
header against the zip directory and against the dtype and shape that the header implies (a
:class:`Layout` the caller derives from it), so an oversized or inconsistent member is refused by
name at the cost of its header. The digest (below) then proves the contents whole; whether they
are sane is checked by the reader of the population (:mod:`xcsf.population_checks`).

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
import math
import os
import zipfile
from pathlib import Path
from typing import Callable, Dict, NamedTuple, Optional, Tuple, Union

import numpy as np

from ._files import atomic_write
from .population import Population

__all__ = ["FORMAT", "VERSION", "SUPPORTED_VERSIONS", "MODEL_ARRAYS", "MAX_HEADER_BYTES", "ModelFileError",
           "ModelFile", "Layout", "write_model_file", "read_model_file", "content_digest", "record_problem"]

FORMAT = "xcsf-model"
VERSION = 1
#: Versions this library reads.
SUPPORTED_VERSIONS = (1,)
#: The arrays every model file holds (version 1).
MODEL_ARRAYS = tuple(f"pop_{f}" for f in Population._fields) + ("condition_low", "condition_scale")
EXTRA_PREFIX = "extra_"

PathLike = Union[str, os.PathLike]


class ModelFileError(ValueError):
    """A model file that is missing, truncated, corrupt, foreign, from a newer version or whose
    contents fail the reader's checks; or a model that may not be written as one (its message
    names the file and what is wrong)."""


#: Largest header member (bytes) a reader accepts: the JSON header, metadata included (an arm
#: model's joint scale and training record take a few kilobytes).
MAX_HEADER_BYTES = 64 * 2 ** 20


class Layout(NamedTuple):
    """The arrays a reader expects, from the header, before it reads them (``read_model_file``):
    ``members``, name -> (dtype, shape) of each model array; ``extra_max``, the most values of an
    ``extra_<name>`` array (1-D float64). Any other member is refused."""
    members: Dict[str, Tuple[np.dtype, tuple]]
    extra_max: int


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
    entry, and ``extras`` are stored as ``extra_<name>``. The header's ``digest`` covers it all.

    Parameters
    ----------
    path : str or PathLike
        The file to write (replaced atomically if it exists).
    header : dict
        The model's JSON-able header entries.
    arrays : dict of str to numpy.ndarray
        The model's arrays, every name of ``MODEL_ARRAYS`` among them.
    checkpoint : dict, optional
        The header's ``checkpoint`` entry (JSON-able).
    extras : dict of str to numpy.ndarray, optional
        Arrays stored as ``extra_<name>``.
    metadata : dict, optional
        The header's ``metadata`` entry (JSON values).

    Raises
    ------
    ValueError
        An array of ``MODEL_ARRAYS`` is missing, or ``path`` is not a regular file.
    TypeError
        ``metadata`` is not a dict.
    OSError
        The file cannot be written: FileNotFoundError for a missing folder, IsADirectoryError for
        a folder, ``WriteError`` (the old file kept) for a failed write.
    """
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


def read_model_file(path: PathLike, layout: Optional[Callable[[dict], Layout]] = None) -> ModelFile:
    """The header and arrays of the model file at ``path``.

    Every member is sized before it is read: the header member (at most ``MAX_HEADER_BYTES``)
    first, then each array's ``.npy`` header against the zip directory's size and, with
    ``layout`` (``layout(header)`` -> :class:`Layout`, e.g. ``XCSF``'s), against the dtype and
    shape the header implies; only then is any array's data read. So a file with an oversized or
    inconsistent member costs no more memory than the model it claims to hold.

    Parameters
    ----------
    path : str or PathLike
        The file.
    layout : callable, optional
        The arrays a header implies; it raises ``ModelFileError`` (words after the file's name)
        for a header it cannot read.

    Returns
    -------
    ModelFile

    Raises
    ------
    FileNotFoundError
        If there is no file.
    IsADirectoryError
        If ``path`` is a folder.
    ModelFileError
        A ValueError naming the file and what is wrong: not an ``.npz`` archive, truncated or
        corrupt, no or a corrupt header, another format or a newer or unknown version, a member
        of the wrong name, dtype, shape or size, a missing member of ``MODEL_ARRAYS``, contents
        that do not match the digest. Arrays are read without pickle (object arrays are refused).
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
        with zipfile.ZipFile(path) as archive:
            members = _members(path, archive)
            if "header" not in members:
                raise ModelFileError(f"{path} is not an XCSF model file (no header)")
            if members["header"].file_size > MAX_HEADER_BYTES:
                raise ModelFileError(f"{path} has a header of {members['header'].file_size} bytes, "
                                     f"more than the {MAX_HEADER_BYTES} a model file's may have")
            with archive.open(members["header"]) as fh:
                spec = _array_header(path, "header", fh, members["header"])
            if spec[0] != np.uint8 or len(spec[1]) != 1:
                raise ModelFileError(f"{path} has a corrupt header (not a byte array)")
            with archive.open(members["header"]) as fh:
                header = _parse_header(path, np.lib.format.read_array(fh, allow_pickle=False))
            expected = None
            if layout is not None:
                try:
                    expected = layout(header)
                except ModelFileError as exc:
                    raise ModelFileError(f"{path} {exc}") from None
            specs = {}
            for name, info in members.items():
                if name != "header":
                    with archive.open(info) as fh:
                        specs[name] = _array_header(path, name, fh, info)
                    if expected is not None:
                        _check_member(path, name, specs[name], expected)
            missing = [name for name in MODEL_ARRAYS if name not in specs]
            if missing:
                raise ModelFileError(f"{path} is an XCSF model file with missing arrays: "
                                     f"{', '.join(missing)}")
            data = {}
            for name in specs:
                with archive.open(members[name]) as fh:
                    data[name] = np.lib.format.read_array(fh, allow_pickle=False)
    except ModelFileError:
        raise
    except MemoryError:
        raise ModelFileError(f"{path} is not a readable XCSF model file (corrupt sizes)") from None
    except Exception as exc:  # noqa: BLE001 - zipfile and numpy raise many kinds on a damaged file
        raise ModelFileError(f"{path} is not a readable XCSF model file (truncated or corrupt?): "
                             f"{type(exc).__name__}: {exc}") from None
    if "digest" in header:
        if header["digest"] != content_digest(header, data):
            raise ModelFileError(f"{path} does not match its digest: the file was edited or damaged "
                                 "after it was written")
    extras = {name[len(EXTRA_PREFIX):]: data.pop(name) for name in list(data)
              if name.startswith(EXTRA_PREFIX)}
    return ModelFile(header, data, extras, path)


def _members(path: Path, archive: zipfile.ZipFile) -> Dict[str, zipfile.ZipInfo]:
    """The archive's members by array name (``name.npy``); a name twice or not ``.npy`` is refused."""
    members = {}
    for info in archive.infolist():
        name = info.filename[:-4] if info.filename.endswith(".npy") else None
        if name is None or name in members:
            raise ModelFileError(f"{path} is not an XCSF model file (member {info.filename!r} "
                                 f"{'twice' if name else 'is not an array'})")
        members[name] = info
    return members


def _array_header(path: Path, name: str, fh, info: zipfile.ZipInfo) -> Tuple[np.dtype, tuple]:
    """dtype and shape from the ``.npy`` header of member ``name`` (open at ``fh``), after checking
    that they account for the member's size in the zip directory."""
    version = np.lib.format.read_magic(fh)
    if version == (1, 0):
        shape, _, dtype = np.lib.format.read_array_header_1_0(fh)
    elif version == (2, 0):
        shape, _, dtype = np.lib.format.read_array_header_2_0(fh)
    else:
        raise ModelFileError(f"{path}: array {name} has an unknown .npy version {version}")
    if dtype.hasobject:
        raise ModelFileError(f"{path}: array {name} holds Python objects (refused: no pickle)")
    size = fh.tell() + dtype.itemsize * math.prod(shape)
    if size != info.file_size:
        raise ModelFileError(f"{path}: array {name} declares {dtype} {shape} ({size} bytes with its "
                             f"header), but its member holds {info.file_size} bytes")
    return dtype, shape


def _check_member(path: Path, name: str, spec: Tuple[np.dtype, tuple], expected: Layout) -> None:
    """Refuses member ``name`` of dtype and shape ``spec`` unless ``expected`` allows it."""
    dtype, shape = spec
    if name in expected.members:
        want = expected.members[name]
        if (dtype, shape) != want:
            raise ModelFileError(f"{path}: array {name} is {dtype} {shape}, expected {want[0]} "
                                 f"{want[1]} (from the header's n_max and fitted dimensions)")
    elif name.startswith(EXTRA_PREFIX):
        if dtype != np.float64 or len(shape) != 1 or shape[0] > expected.extra_max:
            raise ModelFileError(f"{path}: array {name} is {dtype} {shape}, expected at most "
                                 f"{expected.extra_max} float64 values (one per iteration run)")
    else:
        raise ModelFileError(f"{path} is not an XCSF model file of this version (unexpected array "
                             f"{name})")


def _parse_header(path: Path, raw: np.ndarray) -> dict:
    """The header JSON, after checking its format, version and metadata entry."""
    try:
        header = json.loads(raw.tobytes().decode())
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
    if "metadata" in header and not isinstance(header["metadata"], dict):
        raise ModelFileError(f"{path} has a corrupt header (metadata is not a JSON object)")
    return header
