"""The one way this project writes a file: atomically, and JSON strictly.

``atomic_write`` writes through a temporary file beside the target and renames it over the target,
so a crash at any moment leaves the old file or the new one, never half of one. ``write_json`` is
``atomic_write`` for a strict JSON document (no NaN or infinity: they become ``null``), after
``jsonable`` has turned numpy values, tuples and paths into plain JSON values. ``atomic_path`` is
the same for writers that want a file name rather than a file object (ffmpeg, PIL, matplotlib).
"""
from __future__ import annotations

import json
import math
import os
import tempfile
from contextlib import contextmanager
from pathlib import Path
from typing import Any, Callable, Iterator, Optional, Union

import numpy as np

__all__ = ["atomic_write", "atomic_path", "jsonable", "write_json"]


def _temporary_beside(path: Path, suffix: str):
    directory = path.parent if str(path.parent) else Path(".")
    if not directory.is_dir():
        raise FileNotFoundError(f"cannot write {path}: folder {directory} does not exist")
    return tempfile.mkstemp(prefix=f".{path.name}.", suffix=suffix, dir=directory)


def _publish(tmp: str, path: Path) -> None:
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(tmp, 0o666 & ~umask)  # mkstemp makes 0600; the finished file gets the usual permissions
    os.replace(tmp, path)


def atomic_write(path: Union[str, os.PathLike], write: Callable) -> None:
    """Calls ``write(fh)`` on a binary file beside ``path``, syncs it, gives it the usual
    permissions and renames it over ``path``."""
    path = Path(path)
    fd, tmp = _temporary_beside(path, ".tmp")
    try:
        with os.fdopen(fd, "wb") as fh:
            write(fh)
            fh.flush()
            os.fsync(fh.fileno())
        _publish(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


@contextmanager
def atomic_path(path: Union[str, os.PathLike], suffix: Optional[str] = None) -> Iterator[str]:
    """Yields the name of a temporary file beside ``path`` ending in ``suffix`` (default: the
    path's own, so ffmpeg, PIL and matplotlib pick the format from it); when the block ends without
    an exception the file is renamed over ``path``, otherwise deleted."""
    path = Path(path)
    fd, tmp = _temporary_beside(path, ".tmp" + (path.suffix if suffix is None else suffix))
    os.close(fd)
    try:
        yield tmp
        _publish(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def jsonable(obj: Any) -> Any:
    """``obj`` with numpy arrays and scalars, tuples and paths turned into JSON values, dict keys
    into strings, and NaN or infinity into None (strict JSON has neither); anything else unknown
    becomes its ``repr``."""
    if isinstance(obj, dict):
        return {str(k): jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return jsonable(obj.tolist())
    if isinstance(obj, np.generic):
        return jsonable(obj.item())
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    if isinstance(obj, os.PathLike):
        return os.fspath(obj)
    if obj is None or isinstance(obj, (bool, int, float, str)):
        return obj
    return repr(obj)


def write_json(path: Union[str, os.PathLike], data: Any, indent: Optional[int] = None,
               compact: bool = False, make_folder: bool = False) -> None:
    """Writes ``jsonable(data)`` as strict JSON (one trailing newline unless ``compact``) to
    ``path`` atomically. ``compact``: no spaces after separators (large run records);
    ``make_folder``: create the parent folder first."""
    path = Path(path)
    if make_folder:
        path.parent.mkdir(parents=True, exist_ok=True)
    separators = (",", ":") if compact else None
    text = json.dumps(jsonable(data), indent=indent, separators=separators, allow_nan=False)
    if not compact:
        text += "\n"
    atomic_write(path, lambda fh: fh.write(text.encode()))
