"""The one way this project writes a file: atomically, and JSON strictly.

``atomic_write`` writes through a temporary file beside the target and renames it over the target,
so a crash at any moment leaves the old file or the new one, never half of one. ``write_json`` is
``atomic_write`` for a strict JSON document (no NaN or infinity: they become ``null``), after
``jsonable`` has turned numpy values, tuples and paths into plain JSON values. ``atomic_path`` is
the same for writers that want a file name rather than a file object (ffmpeg, PIL, matplotlib).

What every writer here does the same way:

* a symbolic link at the target is written through: the file it points to is replaced (atomically,
  beside that file), the link is kept; a target that is a folder, or a device, pipe or socket (or a
  link to one) is refused by name;
* temporary files are named ``.<name>.<pid>.<random>.tmp`` beside the target; the next write to the
  same target removes the ones a crashed writer left (its process is gone; temporaries of the old
  ``.<name>.<random>.tmp`` pattern once they are ``STALE_AFTER_S`` old), never a live writer's;
* ``write_json("-", data)`` writes the document to standard output.

``check_output_file`` and ``check_output_folder`` are the one check of an output path, for a
command to run before it starts work: a trailing ``/`` names a folder, a missing folder is
created, an unwritable one is refused naming the user's path (not a temporary file), and an output
that is the same file as one of the command's inputs (``same_file``: the same file through a
symbolic link, a hard link or another spelling of its path) is refused naming both.

A write that fails (a full disk, a quota, an I/O error) removes its temporary and raises an
``OSError`` of the same ``errno`` whose message names the file and says that the old file is kept
(or that there was none), never a bare ``[Errno 28] No space left on device``.
"""
from __future__ import annotations

import errno
import json
import math
import os
import re
import stat
import sys
import tempfile
import time
from contextlib import contextmanager
from pathlib import Path
from typing import Any, Callable, Iterable, Iterator, Optional, Union

import numpy as np

__all__ = ["atomic_write", "atomic_path", "jsonable", "write_json", "check_output_file",
           "check_output_folder", "write_target", "clean_stale_temporaries", "same_file", "check_not_inputs",
           "file_kind", "WriteError", "write_failed", "noted", "temporary_beside", "STDOUT"]

#: The path that means standard output (JSON writers only).
STDOUT = "-"
#: Age (seconds) after which a temporary of the old pattern (no process id) counts as a crash's.
STALE_AFTER_S = 600.0


def _folder(path: Path) -> Path:
    return path.parent if str(path.parent) else Path(".")


def file_kind(mode: int) -> str:
    """What a file of ``os.stat`` mode ``mode`` is, in words (``a folder``, ``a character device``, ...)."""
    return ("a regular file" if stat.S_ISREG(mode) else "a folder" if stat.S_ISDIR(mode)
            else "a character device" if stat.S_ISCHR(mode) else "a block device" if stat.S_ISBLK(mode)
            else "a pipe" if stat.S_ISFIFO(mode) else "a socket" if stat.S_ISSOCK(mode)
            else "not a regular file")


def write_target(path: Union[str, os.PathLike], what: str = "output") -> Path:
    """The file a write to ``path`` replaces: ``path`` itself, or the file a symbolic link there
    points to (the link is kept). IsADirectoryError for a folder, ValueError for a device, pipe or
    socket (or a link to one), naming ``path``."""
    path = Path(path)
    target = Path(os.path.realpath(path)) if path.is_symlink() else path
    try:
        mode = os.stat(target).st_mode
    except (FileNotFoundError, NotADirectoryError):  # a missing file, or a parent that is a file
        return target
    except OSError as e:
        raise OSError(f"cannot write {what} {path}: {e.strerror or e}") from None
    if stat.S_ISDIR(mode):
        raise IsADirectoryError(f"cannot write {what} {path}: it is a folder; give a file name")
    if not stat.S_ISREG(mode):
        kind = file_kind(mode)
        link = f" (a link to {target})" if target != path else ""
        raise ValueError(f"cannot write {what} {path}{link}: it is {kind}, not a regular file; "
                         "write a file (JSON outputs take '-' for standard output)")
    return target


def _temp_pattern(name: str) -> "re.Pattern[str]":
    return re.compile(r"\." + re.escape(name) + r"\.(?:(\d+)\.)?[A-Za-z0-9_]{8}\.tmp(?:\.[^.]*)?\Z")


def _alive(pid: int) -> bool:
    if pid == os.getpid():
        return True
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except OSError:  # another user's process
        return True
    return True


def clean_stale_temporaries(path: Union[str, os.PathLike]) -> list:
    """Removes the temporaries that crashed writers of ``path`` left beside it (see the module
    docstring); returns the paths removed. Never raises for a file it cannot remove."""
    path = Path(path)
    folder = _folder(path)
    pattern = _temp_pattern(path.name)
    removed = []
    try:
        names = os.listdir(folder)
    except OSError:
        return removed
    now = time.time()
    for name in names:
        m = pattern.match(name)
        if m is None:
            continue
        tmp = folder / name
        try:
            if m.group(1) is not None:
                stale = not _alive(int(m.group(1)))
            else:
                stale = now - os.lstat(tmp).st_mtime > STALE_AFTER_S
            if stale:
                os.unlink(tmp)
                removed.append(tmp)
        except OSError:
            continue
    return removed


def temporary_beside(path: Path, suffix: str):
    """``(fd, name)`` of a new temporary beside ``path`` named ``.<name>.<pid>.<random><suffix>``
    (``suffix`` starting ``.tmp``, so that ``clean_stale_temporaries`` knows it), after removing the
    temporaries crashed writers of ``path`` left; FileNotFoundError naming a missing folder."""
    directory = _folder(path)
    if not directory.is_dir():
        raise FileNotFoundError(f"cannot write {path}: folder {directory} does not exist")
    clean_stale_temporaries(path)
    return tempfile.mkstemp(prefix=f".{path.name}.{os.getpid()}.", suffix=suffix, dir=directory)


def _make_folder(folder: Path, what: str, user_path) -> None:
    """Creates ``folder`` (and its parents); a component that exists and is not a folder is named."""
    missing = []
    probe = folder
    while not probe.exists() and not probe.is_symlink():
        missing.append(probe)
        if probe.parent == probe:
            break
        probe = probe.parent
    if probe.exists() and not probe.is_dir():
        raise NotADirectoryError(f"cannot write {what} {user_path}: {probe} is a file, not a folder")
    for d in reversed(missing):
        try:
            d.mkdir()
        except FileExistsError:
            if not d.is_dir():
                raise NotADirectoryError(f"cannot write {what} {user_path}: {d} is a file, not a "
                                         "folder") from None
        except OSError as e:
            raise type(e)(f"cannot write {what} {user_path}: cannot create folder {d}: "
                          f"{e.strerror or e}") from None


def _probe_writable(folder: Path, what: str, user_path) -> None:
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".xcsf-probe.{os.getpid()}.", suffix=".tmp", dir=folder)
    except OSError as e:
        raise PermissionError(f"cannot write {what} {user_path}: folder {folder} is not writable "
                              f"({e.strerror or e})") from None
    os.close(fd)
    os.unlink(tmp)


def _stat(path) -> Optional[os.stat_result]:
    try:
        return os.stat(path)
    except (OSError, ValueError):
        return None


def same_file(a: Union[str, os.PathLike], b: Union[str, os.PathLike]) -> bool:
    """Whether the paths ``a`` and ``b`` name one file: the same device and inode where both exist
    (so also through a symbolic link, a hard link or another spelling of the path), the same
    resolved path where neither does (a file yet to be written under two spellings)."""
    sa, sb = _stat(a), _stat(b)
    if sa is not None and sb is not None:
        return (sa.st_dev, sa.st_ino) == (sb.st_dev, sb.st_ino)
    if sa is None and sb is None:
        return os.path.realpath(a) == os.path.realpath(b)
    return False


def _how_same(a, b) -> str:
    if os.path.islink(a) or os.path.islink(b):
        return " (through a symbolic link)"
    if os.path.realpath(a) != os.path.realpath(b):
        return " (a hard link to it)"
    return "" if os.fspath(a) == os.fspath(b) else " (another spelling of its path)"


def check_not_inputs(path: Union[str, os.PathLike], what: str, inputs: Iterable = ()) -> None:
    """ValueError if the output ``path`` is the same file (``same_file``) as one of ``inputs``, pairs
    (what, path) such as ``("--model", "m.npz")`` (None paths skipped), naming both: a command never
    writes over what it reads."""
    hit = _input_at(path, inputs)
    if hit is not None:
        raise ValueError(f"{what} {os.fspath(path)} is the same file as {hit}: a command never writes over its "
                         f"inputs; give {what} another path")


def _input_at(path, inputs) -> Optional[str]:
    """``"<what> <path> (how)"`` of the first of ``inputs`` that is the same file as ``path``, or None."""
    for in_what, in_path in inputs:
        if in_path is None or os.fspath(in_path) == STDOUT:
            continue
        if same_file(path, in_path):
            return f"{in_what} {os.fspath(in_path)}{_how_same(path, in_path)}"
    return None


def check_output_file(path: Union[str, os.PathLike], what: str = "--out", stdout: bool = False,
                      reserved_suffixes: tuple = (), inputs: Iterable = ()) -> Optional[Path]:
    """Checks, before any work, that a file can be written at ``path``; returns it as a Path (None
    for ``-`` where ``stdout`` is allowed). Creates a missing folder. Refused by name: ``-`` where
    standard output is not allowed, a path ending in ``/`` (a folder's name), an existing folder, a
    device, pipe or socket or a link to one, a parent that is a file, a folder that cannot be
    written, a name ending in one of ``reserved_suffixes``, the same file as one of ``inputs``
    (``check_not_inputs``)."""
    text = os.fspath(path)
    if text == STDOUT:
        if stdout:
            return None
        raise ValueError(f"{what} -: this output is not JSON and cannot go to standard output; give "
                         "a file name")
    if not text:
        raise ValueError(f"{what}: an empty path; give a file name")
    if text.endswith("/") or text.endswith(os.sep):
        raise IsADirectoryError(f"{what} {text} ends in '/', so it names a folder; give a file name")
    for suffix in reserved_suffixes:
        if text.endswith(suffix):
            raise ValueError(f"{what} {text}: names ending in {suffix} are reserved (another model's "
                             "sidecar); give another file name")
    p = Path(text)
    check_not_inputs(p, what, inputs)
    target = write_target(p, what)
    _make_folder(_folder(target), what, text)
    _probe_writable(_folder(target), what, text)
    return p


def check_output_folder(path: Union[str, os.PathLike], what: str = "--out", writes: Iterable[str] = (),
                        inputs: Iterable = ()) -> Path:
    """Checks, before any work, that files can be written into the folder ``path`` (created if
    missing); refused by name: an existing non-folder, a parent that is a file, an unwritable
    folder, and a file there that the command writes (``writes``: names or glob patterns relative
    to the folder, such as ``results.json`` or ``videos/test_*.mp4``) that is the same file as one
    of ``inputs`` (``check_not_inputs``)."""
    text = os.fspath(path)
    if not text or text == STDOUT:
        raise ValueError(f"{what} {text!r}: give a folder")
    p = Path(text)
    if p.exists() and not p.is_dir():
        raise NotADirectoryError(f"cannot write into {what} {text}: it exists and is not a folder")
    inputs = [(w, i) for w, i in inputs if i is not None]
    if inputs and p.is_dir():
        for pattern in writes:
            for written in sorted(p.glob(pattern)) if any(c in pattern for c in "*?[") else [p / pattern]:
                hit = _input_at(written, inputs) if os.path.lexists(written) else None
                if hit is not None:
                    raise ValueError(f"{what} {text} would write {written} over {hit}: a command never writes "
                                     f"over its inputs; give {what} another folder")
    _make_folder(p, what, text)
    _probe_writable(p, what, text)
    return p


def _publish(tmp: str, path: Path) -> None:
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(tmp, 0o666 & ~umask)  # mkstemp makes 0600; the finished file gets the usual permissions
    os.replace(tmp, path)


#: The errors of a write that ran out of room or failed on the device (``atomic_path`` names these).
_STORAGE_ERRORS = frozenset({errno.ENOSPC, errno.EDQUOT, errno.EFBIG, errno.EIO, errno.EROFS})


class WriteError(OSError):
    """A write that failed (``errno`` that of the cause), its message naming the file, the cause and
    what is on disk now: the old file kept, or none written (``write_failed``)."""

    def __str__(self) -> str:
        return str(self.args[0]) if self.args else super().__str__()


def write_failed(error: OSError, path, existed: bool) -> WriteError:
    """The ``WriteError`` that a failed write of ``path`` raises (``error`` itself if it is one)."""
    if isinstance(error, WriteError):
        return error
    kept = "the old file is kept" if existed else "no file was written"
    e = WriteError(f"cannot write {os.fspath(path)}: {error.strerror or error}; {kept}")
    e.errno, e.filename = error.errno, os.fspath(path)
    return e


def noted(error: OSError, note: str) -> WriteError:
    """``error`` as a ``WriteError`` (same ``errno`` and file) with ``note`` added to its message: what
    the failed write means for the caller's work (a trained model lost, a run to resume)."""
    e = WriteError(f"{error}; {note}")
    e.errno, e.filename = error.errno, error.filename
    return e


def atomic_write(path: Union[str, os.PathLike], write: Callable) -> None:
    """Calls ``write(fh)`` on a binary file beside ``path``, syncs it, gives it the usual
    permissions and renames it over ``path``. A failed write (``OSError``) leaves the old file and no
    temporary, and raises ``write_failed``'s error."""
    user = path
    path = write_target(path)
    existed = path.exists()
    try:
        fd, tmp = temporary_beside(path, ".tmp")
    except FileNotFoundError:
        raise
    except OSError as e:
        raise write_failed(e, user, existed) from None
    try:
        with os.fdopen(fd, "wb") as fh:
            write(fh)
            fh.flush()
            os.fsync(fh.fileno())
        _publish(tmp, path)
    except BaseException as e:
        if os.path.exists(tmp):
            os.unlink(tmp)
        if isinstance(e, OSError):
            raise write_failed(e, user, existed) from None
        raise


@contextmanager
def atomic_path(path: Union[str, os.PathLike], suffix: Optional[str] = None) -> Iterator[str]:
    """Yields the name of a temporary file beside ``path`` ending in ``suffix`` (default: the
    path's own, so ffmpeg, PIL and matplotlib pick the format from it); when the block ends without
    an exception the file is renamed over ``path``, otherwise deleted."""
    user = path
    path = write_target(path)
    existed = path.exists()
    fd, tmp = temporary_beside(path, ".tmp" + (path.suffix if suffix is None else suffix))
    os.close(fd)
    try:
        yield tmp
        _publish(tmp, path)
    except BaseException as e:
        if os.path.exists(tmp):
            os.unlink(tmp)
        if isinstance(e, OSError) and e.errno in _STORAGE_ERRORS:
            raise write_failed(e, user, existed) from None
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
    ``make_folder``: create the parent folder first. ``path`` ``-``: standard output."""
    separators = (",", ":") if compact else None
    text = json.dumps(jsonable(data), indent=indent, separators=separators, allow_nan=False)
    if not compact:
        text += "\n"
    if os.fspath(path) == STDOUT:
        sys.stdout.write(text if text.endswith("\n") else text + "\n")
        sys.stdout.flush()
        return
    path = Path(path)
    if make_folder:
        _make_folder(_folder(path), "output", path)
    atomic_write(path, lambda fh: fh.write(text.encode()))


def unique_keys_hook(where) -> Callable:
    """A ``json.loads`` ``object_pairs_hook`` that refuses an object with a repeated key (which
    ``json`` would silently resolve to the last value), naming ``where`` and the first such key."""
    def hook(pairs):
        if len(pairs) > 1 and len({k for k, _ in pairs}) < len(pairs):
            seen = set()
            dup = next(k for k, _ in pairs if k in seen or seen.add(k))
            raise ValueError(f"{where}: duplicate key {dup!r} in a JSON object")
        return dict(pairs)
    return hook
