"""Reading a learned arm model of either kind from its file: ``load_model(path)`` takes the kind
the file says, ``load_model(path, "forward")`` refuses an inverse model by name (and the reverse)."""
from __future__ import annotations

import os
from pathlib import Path

from tasks.learned.base import ArmModel
from tasks.learned.forward import ArmForwardModel
from tasks.learned.inverse import ArmInverseModel
from tasks.learned.record import kind_of_entry, read_arm_file

__all__ = ["MODEL_CLASSES", "load_model"]

#: The class of each model kind.
MODEL_CLASSES = {"forward": ArmForwardModel, "inverse": ArmInverseModel}


def load_model(path: str | os.PathLike, kind: str | None = None) -> ArmModel:
    """The model in ``path``.

    Parameters
    ----------
    path : path-like
        A model file written by the model's ``save`` (``xcsf-arm train``).
    kind : {'forward', 'inverse'} or None
        The model kind wanted (a file of the other kind is refused by name); None: as the file says.

    Returns
    -------
    ArmForwardModel or ArmInverseModel

    Raises
    ------
    ValueError
        ``kind`` is neither None, 'forward' nor 'inverse'.
    ModelLoadError
        The file is missing, not a model file, corrupt, of the other kind, or not a model of its arm.
    """
    if kind not in (None, *MODEL_CLASSES):
        raise ValueError(f"kind must be None, 'forward' or 'inverse', got {kind!r}")
    if kind is None:
        _model, entry = read_arm_file(Path(path))
        kind = kind_of_entry(entry)
    return MODEL_CLASSES[kind].load(path)
