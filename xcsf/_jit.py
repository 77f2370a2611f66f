"""One place that decides how the learning kernels are compiled.

The kernels are plain Python over numpy arrays. Numba compiles them (``cache=True`` keeps the
machine code between runs); with ``NUMBA_DISABLE_JIT=1`` the very same code runs as ordinary
Python, which is the slow reference path the tests compare the fast one against.

``njit_inline`` is for the tiny per-classifier helpers called thousands of times per iteration
(distance, linear output): a real call passes every array as a struct, which costs more than the
arithmetic, so they are inlined into their callers.

Numba keys a cached function on its own source file only: ``learning.learn`` compiled with an old
``evolution.run_ga`` stays cached when only ``evolution.py`` changes (an edit, or an upgrade that
leaves ``learning.py`` alone), and silently runs the old code. So the cache in this package's
``__pycache__`` is stamped with a hash of every module here and emptied when the hash changes.
"""
import hashlib
import os
from pathlib import Path

import numba

_HERE = Path(__file__).resolve().parent
_STAMP = "numba-sources.sha256"


def _sources_digest() -> str:
    h = hashlib.sha256(numba.__version__.encode())
    for path in sorted(_HERE.glob("*.py")):
        h.update(path.name.encode())
        h.update(path.read_bytes())
    return h.hexdigest()


def _drop_stale_cache() -> None:
    """Deletes this package's numba cache files if any module changed since they were written."""
    cache = _HERE / "__pycache__"
    digest = _sources_digest()
    try:
        if (cache / _STAMP).read_text() == digest:
            return
    except OSError:
        pass
    try:
        cache.mkdir(exist_ok=True)
        for f in list(cache.glob("*.nbi")) + list(cache.glob("*.nbc")):
            f.unlink(missing_ok=True)
        tmp = cache / f".{_STAMP}.{os.getpid()}"
        tmp.write_text(digest)
        os.replace(tmp, cache / _STAMP)
    except OSError:   # a read-only install: numba then caches elsewhere or not at all
        pass


_drop_stale_cache()
njit = numba.njit(cache=True, nogil=True)
njit_inline = numba.njit(cache=True, nogil=True, inline="always")
