"""One place that decides how the learning kernels are compiled.

The kernels are plain Python over numpy arrays. Numba compiles them (``cache=True`` keeps the
machine code between runs); with ``NUMBA_DISABLE_JIT=1`` the very same code runs as ordinary
Python, which is the slow reference path the tests compare the fast one against.

**Small dimensions as compile-time constants.** The condition dimension ``k`` and the prediction
input length ``p`` are tiny (2 to 9), and a loop over a run-time ``k`` costs more in counters and
reloads than its few multiply-adds. The entry points (``learning.learn``, ``predict``, ...) pass
them as ``static(k)``, a value whose numba *type* carries the number; a kernel turns it back into
an int with ``size(...)``, which numba types as a literal (``Literal[int](3)``). Every function
that receives it is then compiled for that value: its loops have constant trip counts, which
LLVM unrolls and vectorises, and ``local_array`` can put work arrays of that size on the stack.
Only the ``k`` and ``p`` of the model at hand are compiled, and each is cached separately. Wide
inputs (a dimension above ``MAX_STATIC``) take the same code with that dimension a run-time
integer and their work arrays on the heap: one compiled version serves every width.

``njit_inline`` is for the tiny per-classifier helpers called thousands of times per iteration;
``njit_vec`` for loops meant to vectorise (numpy's error model: a division by zero gives inf or
nan instead of raising, which would stop the vectorisation).

**Cache validity.** Numba keys a cached function on its own source file only: ``learning.learn``
compiled with an old ``evolution.run_ga`` would stay cached when only ``evolution.py`` changed,
and silently run the old code. The locator below (used for this package's files only) stamps
each cached function with a digest of its own module *and of every module of this package it
imports, transitively* (read from the ``import`` statements). A kernel can only call code it can
reach through those imports, so an edit invalidates exactly the kernels that may have inlined or
linked the edited code, and nothing else; numba then recompiles and overwrites them. No cache
file is ever deleted.
"""
import ast
import contextlib
import hashlib
import logging
import math
import os
from pathlib import Path

import llvmlite.binding as llvm
import numba
import numpy as np
from numba.core import caching, cgutils, types
from numba.core.extending import intrinsic, overload

log = logging.getLogger("xcsf")
_HERE = Path(__file__).resolve().parent


# ---------------------------------------------------------------------------------- cache stamps
def _package_imports(path: Path):
    """Modules of ``path``'s package that ``path`` imports (relative or absolute imports)."""
    here = path.parent
    found = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.ImportFrom):
            if node.level == 1 and node.module:
                found.add(node.module.split(".")[0])
            elif node.level == 1:
                found.update(a.name for a in node.names)
            elif node.level == 0 and node.module and node.module.split(".")[0] == here.name:
                parts = node.module.split(".")
                found.update([parts[1]] if len(parts) > 1 else [a.name for a in node.names])
        elif isinstance(node, ast.Import):
            for a in node.names:
                parts = a.name.split(".")
                if parts[0] == here.name and len(parts) > 1:
                    found.add(parts[1])
    return {here / f"{name}.py" for name in found if (here / f"{name}.py").exists()}


def dependency_digest(path) -> str:
    """sha256 over ``path`` and every module of this package it imports, transitively."""
    path = Path(path).resolve()
    seen, todo = set(), [path]
    while todo:
        p = todo.pop()
        if p not in seen:
            seen.add(p)
            todo.extend(_package_imports(p) - seen)
    h = hashlib.sha256()
    for p in sorted(seen):
        h.update(p.name.encode() + b"\0" + p.read_bytes() + b"\0")
    return h.hexdigest()


class _DependencyStampLocator:
    """Numba's own locator for a function of this package (same cache folder, same files), with
    the source stamp replaced by ``dependency_digest`` of the function's module."""

    def __init__(self, inner, py_file):
        self._inner = inner
        self._py_file = py_file

    def ensure_cache_path(self):
        self._inner.ensure_cache_path()

    def get_cache_path(self):
        return self._inner.get_cache_path()

    def get_disambiguator(self):
        return self._inner.get_disambiguator()

    def get_source_stamp(self):
        st = os.stat(self._py_file)
        return ("xcsf-deps", _digest_cached(self._py_file, st.st_mtime_ns, st.st_size))

    @classmethod
    def from_function(cls, py_func, py_file):
        try:
            if Path(py_file).resolve().parent != _HERE:
                return None
        except OSError:
            return None
        for other in caching.CacheImpl._locator_classes:
            if other is cls:
                continue
            inner = other.from_function(py_func, py_file)
            if inner is not None:
                return cls(inner, py_file)
        return None


_digests = {}


def _digest_cached(py_file, mtime, size):
    key = (py_file, mtime, size)
    if key not in _digests:
        _digests[key] = dependency_digest(py_file)
    return _digests[key]


if _DependencyStampLocator not in caching.CacheImpl._locator_classes:
    caching.CacheImpl._locator_classes.insert(0, _DependencyStampLocator)

njit = numba.njit(cache=True, nogil=True)
njit_inline = numba.njit(cache=True, nogil=True, inline="always")
njit_vec = numba.njit(cache=True, nogil=True, error_model="numpy")


# --------------------------------------------------------------------- compile-time dimensions
#: Largest ``k`` or ``p`` compiled as a constant (``static``): the project runs 2 to 9. Beyond it
#: the kernels take the dimension as an ordinary run-time integer, one compiled version for every
#: such width (numba refuses tuples of 1000 or more, the form a constant travels in, and a
#: version per width would compile again for each).
MAX_STATIC = 16


def static(n: int):
    """``n`` in a form whose numba type carries the value (a tuple of ``n`` zeros), for the
    entry points' ``k`` and ``p``; ``size`` turns it back into an int inside a kernel. Above
    ``MAX_STATIC``, ``n`` itself (a run-time value)."""
    n = int(n)
    return (0,) * n if n <= MAX_STATIC else n


def size(dim):
    """The int that ``static`` encoded; in compiled code a literal (a compile-time constant) up
    to ``MAX_STATIC``."""
    return dim if isinstance(dim, int) else len(dim)


@intrinsic
def _size(typingctx, dim):
    n = len(dim)

    def codegen(context, builder, signature, args):
        return context.get_constant(types.intp, n)
    return types.IntegerLiteral(n)(dim), codegen


@overload(size, jit_options={"cache": True, "nogil": True})
def _size_compiled(dim):
    if isinstance(dim, types.Integer):
        return lambda dim: dim
    return lambda dim: _size(dim)


#: Largest ``local_array`` (bytes) put on the stack: 8192 floats, the ``(p, p, 32)`` block of
#: ``learning.update_members`` at p = ``MAX_STATIC``. The stack is 8 MiB for the main thread
#: (``ulimit -s``) and may be less for others; ``(p, p, 32)`` floats pass 8 MiB at p = 182 (a fit
#: of 200 columns died with SIGSEGV when every size went on the stack).
STACK_ARRAY_BYTES = 64 * 1024


def local_array(*shape):
    """A float64 work array of the ``shape`` given, its contents undefined. Compiled with
    compile-time sizes (``p`` from ``size``) of at most ``STACK_ARRAY_BYTES``, it lives on the
    stack: no allocation, and LLVM knows that it overlaps no other array, so loops over it
    vectorise without run-time overlap checks. Otherwise (run-time or larger sizes), and in plain
    Python, it is ``np.empty(shape)`` on the heap: the same numbers."""
    return np.empty(shape)


def on_stack(dims) -> bool:
    """Whether ``local_array`` puts an array of the compile-time sizes ``dims`` on the stack."""
    return 8 * math.prod(max(0, n) for n in dims) <= STACK_ARRAY_BYTES


@intrinsic
def _local_array(typingctx, shape):
    if not all(isinstance(n, types.IntegerLiteral) for n in shape):
        return None
    dims = [max(0, n.literal_value) for n in shape]
    arrty = types.Array(types.float64, len(dims), "C")

    def codegen(context, builder, signature, args):
        intp = context.get_value_type(types.intp)
        data = cgutils.alloca_once(builder, context.get_value_type(types.float64),
                                   size=max(1, math.prod(dims)))
        strides, step = [], 8
        for n in reversed(dims):
            strides.insert(0, step)
            step *= n
        ary = context.make_array(arrty)(context, builder)
        context.populate_array(ary, data=data, shape=[intp(n) for n in dims],
                               strides=[intp(s) for s in strides], itemsize=intp(8), meminfo=None)
        return ary._getvalue()
    return arrty(shape), codegen


# prefer_literal: numba tries an overload with the sizes' plain integer types first and with their
# literal types only if that fails; the literal types must come first, or every size would take
# the heap branch below
@overload(local_array, prefer_literal=True, jit_options={"cache": True, "nogil": True})
def _local_array_compiled(*shape):
    if not all(isinstance(n, types.Integer) for n in shape):
        raise numba.errors.TypingError("local_array takes integer sizes")
    if all(isinstance(n, types.IntegerLiteral) for n in shape) and on_stack(
            [n.literal_value for n in shape]):
        return lambda *shape: _local_array(shape)
    return lambda *shape: np.empty(shape)


# ---------------------------------------------------------------------------- compile progress
class _CompileNote(numba.core.event.Listener):
    """Logs once when numba starts compiling (not when it loads from the cache) ``what``."""

    def __init__(self, what):
        self.what, self.said = what, False

    def on_start(self, event):
        if not self.said:
            self.said = True
            log.warning("compiling %s, once (cached for later runs) ...", self.what)

    def on_end(self, event):
        pass


#: LLVM's threshold for unrolling a loop fully, while the kernels compile (its default at numba's
#: -O3 is 300, too low for the RLS step at p >= 6 once it sits in the loop over the members: that
#: loop then does not vectorise, and the update costs twice as much)
UNROLL_THRESHOLD = 1000
_LLVM_DEFAULT_UNROLL_THRESHOLD = 300


@contextlib.contextmanager
def compiling(what):
    """Context for a kernel's first call: a log line if numba compiles anything inside it (not
    when it loads from its cache), and LLVM's ``UNROLL_THRESHOLD`` while it does; the setting
    goes back to LLVM's default afterwards, for other numba code of the process."""
    llvm.set_option("", f"-unroll-threshold={UNROLL_THRESHOLD}")
    try:
        with numba.core.event.install_listener("numba:compile", _CompileNote(what)):
            yield
    finally:
        llvm.set_option("", f"-unroll-threshold={_LLVM_DEFAULT_UNROLL_THRESHOLD}")
