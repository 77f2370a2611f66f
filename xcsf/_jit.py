"""One place that decides how the learning kernels are compiled.

The kernels are plain Python over numpy arrays. Numba compiles them (``cache=True`` keeps the
machine code between runs); with ``NUMBA_DISABLE_JIT=1`` the very same code runs as ordinary
Python, which is the slow reference path the tests compare the fast one against.

``njit_inline`` is for the tiny per-classifier helpers called thousands of times per iteration
(distance, linear output): a real call passes every array as a struct, which costs more than the
arithmetic, so they are inlined into their callers.
"""
import numba

njit = numba.njit(cache=True, nogil=True)
njit_inline = numba.njit(cache=True, nogil=True, inline="always")
