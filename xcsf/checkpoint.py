"""Checkpoints of long training runs, so a killed run resumes where it stopped.

A checkpoint is an ordinary model file (:mod:`xcsf.io`: the population, the learning iteration
``n_iter_`` and the model's random generator state) with two additions: a ``checkpoint`` entry in
the header, a JSON object with the training loop's own state (its kind, its position, the
configuration it checks a resumed run against, other random generators' states), and arrays stored
as ``extra_<name>`` (for instance the errors of a learning-curve stretch not yet reported). It is
written atomically like every model file (temporary file, then rename), so a run killed at any
moment, even while writing a checkpoint, leaves the previous checkpoint intact. ``XCSF.load`` reads
a checkpoint as the model it holds.

Used by ``XCSF.fit(..., checkpoint=path, checkpoint_every=N, resume=True)`` and by
``tasks.training.train_arm_model`` (``xcsf-arm train --checkpoint PATH``).

This module builds on :mod:`xcsf.io` alone, not on the estimator: a model gives its file state
(``model._to_file_state()``) to ``save_checkpoint``, and ``load_checkpoint`` hands the file state
to the class it is given (``model_type._from_file_state``, e.g. ``load_checkpoint(path, XCSF)``).
"""
from __future__ import annotations

import copy
import hashlib
import json
import logging
import os
from pathlib import Path
from typing import Any, Dict, NamedTuple, Optional, Protocol, Tuple, Union

import numpy as np

from .io import ModelFile, ModelFileError, read_model_file, record_problem, write_model_file

__all__ = ["CHECKPOINT_FORMAT", "CHECKPOINT_VERSION", "Checkpoint", "CheckpointMismatch",
           "save_checkpoint", "load_checkpoint", "rng_state", "restore_rng", "data_digest",
           "check_same_run", "check_checkpoint_file"]

log = logging.getLogger(__name__)

CHECKPOINT_FORMAT = "xcsf-checkpoint"
CHECKPOINT_VERSION = 1


class CheckpointMismatch(ValueError):
    """A checkpoint that belongs to another run (other data, parameters or length)."""


class Checkpoint(NamedTuple):
    """What ``load_checkpoint`` returns: the model (None unless a ``model_type`` was given), the
    loop's state (JSON) and extra arrays."""
    model: Any
    state: dict
    arrays: Dict[str, np.ndarray]


class HasFileState(Protocol):
    """What ``save_checkpoint`` needs of a model (``XCSF`` is one)."""

    def _to_file_state(self, where: str) -> Tuple[dict, Dict[str, np.ndarray]]: ...


def rng_state(generator: np.random.Generator) -> dict:
    """A JSON-able copy of a numpy Generator's state (``restore_rng`` rebuilds it).

    Parameters
    ----------
    generator : numpy.random.Generator
        The generator (not changed).

    Returns
    -------
    dict
        ``class``: the bit generator's class name; ``state``: its state.
    """
    bitgen = generator.bit_generator
    return {"class": type(bitgen).__name__, "state": copy.deepcopy(bitgen.state)}


def restore_rng(state: dict) -> np.random.Generator:
    """The Generator whose state ``rng_state`` recorded.

    Parameters
    ----------
    state : dict
        What ``rng_state`` returned (as read back from a checkpoint).

    Returns
    -------
    numpy.random.Generator

    Raises
    ------
    ModelFileError
        ``state`` is not a valid generator state.
    """
    try:
        bitgen = getattr(np.random, state["class"])()
        bitgen.state = state["state"]
    except (KeyError, TypeError, ValueError, AttributeError) as exc:
        raise ModelFileError(f"checkpoint holds an invalid random generator state: {exc!r}") from None
    return np.random.Generator(bitgen)


def data_digest(*arrays: np.ndarray) -> str:
    """A SHA-256 of arrays' shapes, dtypes and bytes: a resumed run checks it sees the same data.

    Parameters
    ----------
    *arrays : numpy.ndarray
        The data, in order.

    Returns
    -------
    str
        The digest in hex.
    """
    h = hashlib.sha256()
    for a in arrays:
        a = np.ascontiguousarray(a)
        h.update(repr((a.shape, a.dtype.str)).encode())
        h.update(a.tobytes())
    return h.hexdigest()


def _jsonable(obj):
    return json.loads(json.dumps(obj))


def save_checkpoint(path: Union[str, os.PathLike], model: HasFileState, state: dict,
                    arrays: Optional[dict] = None) -> None:
    """Writes ``model`` (a fitted ``XCSF``) plus the loop's ``state`` (JSON-able) and ``arrays``
    to ``path``, atomically.

    Parameters
    ----------
    path : str or PathLike
        The checkpoint file (replaced atomically if it exists).
    model : HasFileState
        A fitted ``XCSF``.
    state : dict
        The training loop's state (JSON-able): the header's ``checkpoint`` entry.
    arrays : dict, optional
        Arrays stored as ``extra_<name>``.

    Raises
    ------
    NotFittedError
        ``model`` is not fitted.
    ValueError
        A model that may not be written (``ModelFileError``), or ``path`` not a regular file.
    OSError
        The file cannot be written (``WriteError``: the previous checkpoint is kept).
    """
    header, model_arrays = model._to_file_state(f"cannot write checkpoint {path}")
    entry = {"format": CHECKPOINT_FORMAT, "version": CHECKPOINT_VERSION, **_jsonable(state)}
    write_model_file(path, header, model_arrays, checkpoint=entry, extras=arrays)
    log.debug("checkpoint written to %s at iteration %d", path, model.n_iter_)


def load_checkpoint(path: Union[str, os.PathLike], model_type: Optional[type] = None) -> Checkpoint:
    """Reads a checkpoint written by ``save_checkpoint``; with ``model_type`` (``XCSF``) also the
    model it holds (``model_type._from_file_state``), else ``Checkpoint.model`` is None.

    FileNotFoundError if there is no file; ``ModelFileError`` naming the problem if the file is not
    a model file (see ``xcsf.io``), is a plain model file without checkpoint state, or is a
    checkpoint of a newer version (and, with ``model_type``, if the model in it is invalid).

    Parameters
    ----------
    path : str or PathLike
        A file written by ``save_checkpoint``.
    model_type : type, optional
        The model's class (``XCSF``); None: the model is not built.

    Returns
    -------
    Checkpoint
        ``model`` (None without ``model_type``), ``state`` and ``arrays``.

    Raises
    ------
    FileNotFoundError
        There is no file (IsADirectoryError: a folder).
    ModelFileError
        Not a model file, a model file without checkpoint state, a checkpoint of a newer version,
        or (with ``model_type``) an invalid model in it.
    """
    file: ModelFile = read_model_file(path, getattr(model_type, "_file_layout", None))
    state = file.header.get("checkpoint")
    problem = record_problem(state, CHECKPOINT_FORMAT, CHECKPOINT_VERSION, "a checkpoint")
    if problem:
        raise ModelFileError(f"{path} {problem}" + (" (an XCSF model file without checkpoint state)"
                                                      if problem.startswith("is not") else ""))
    model = None if model_type is None else model_type._from_file_state(file)
    return Checkpoint(model, state, file.extras)


def check_checkpoint_file(path: Union[str, os.PathLike]) -> None:
    """Refuses, before any work, a checkpoint path that cannot be written: a missing folder
    (FileNotFoundError) or a folder given as the file (IsADirectoryError).

    Parameters
    ----------
    path : str or PathLike
        The checkpoint file to be written.

    Raises
    ------
    FileNotFoundError
        Its folder does not exist.
    IsADirectoryError
        ``path`` is a folder.
    """
    folder = os.path.dirname(os.fspath(path)) or "."
    if not os.path.isdir(folder):
        raise FileNotFoundError(f"cannot write checkpoints: folder {folder} does not exist")
    if os.path.isdir(path):
        raise IsADirectoryError(f"checkpoint {path} is a folder; give a file name")


def check_same_run(path: Union[str, os.PathLike], saved: dict, expected: dict) -> None:
    """Raises ``CheckpointMismatch`` naming the first entry of ``expected`` that ``saved`` differs in.

    Parameters
    ----------
    path : str or PathLike
        The checkpoint (for the message).
    saved : dict
        The run configuration the checkpoint holds.
    expected : dict
        This run's configuration.

    Raises
    ------
    CheckpointMismatch
        ``saved`` differs from ``expected`` in an entry (a sub-entry of a dict is named).
    """
    saved, expected = _jsonable(saved), _jsonable(expected)
    for key, value in expected.items():
        there = saved.get(key)
        if there == value:
            continue
        name = key
        if isinstance(there, dict) and isinstance(value, dict):   # name the differing sub-entry
            for sub in sorted(set(there) | set(value)):
                if there.get(sub) != value.get(sub):
                    name, there, value = f"{key}.{sub}", there.get(sub), value.get(sub)
                    break
        raise CheckpointMismatch(
            f"checkpoint {Path(path)} belongs to another run: its {name} is {_short(there)}, this "
            f"run's is {_short(value)}; delete the checkpoint or rerun with the options it was "
            "written with")


def _short(v, limit=120):
    text = json.dumps(v, sort_keys=True)
    return text if len(text) <= limit else text[:limit] + "..."
