"""Inputs of any width: dimensions above ``_jit.MAX_STATIC`` run with run-time sizes and their work
arrays on the heap (a fit of 200 columns died with SIGSEGV when every work array was on the stack).

The fits run in a child process, so that a crash fails the test instead of ending pytest. Times
and memory at 200, 500 and 1000 columns: ``benchmarks/wide_inputs.py``.
"""
from __future__ import annotations

import subprocess
import sys
import textwrap

import numba
import numpy as np
import pytest

from tests._helpers import ENV, ROOT
from xcsf import XCSF
from xcsf._jit import MAX_STATIC, STACK_ARRAY_BYTES, local_array, on_stack, size, static

CHILD = textwrap.dedent("""
    import hashlib, numpy as np
    import xcsf._jit
    from xcsf import XCSF
    from xcsf.population import Population
    rng = np.random.default_rng(0)
    X = rng.random((50, 200))
    model = XCSF(n_max=20, random_state=0).fit(X, X.sum(1), n_iter=100)
    assert model.population_.gain.shape[1] == 201 and np.all(np.isfinite(model.predict(X)))
    print("wide ok")
    # the same small fit with its dimensions as compile-time constants and as run-time values
    x = rng.random((300, 2))
    def digest():
        m = XCSF(n_max=30, random_state=1).fit(x, np.sin(4 * x.sum(1)), n_iter=600)
        h = hashlib.sha256(m.predict(x).tobytes())
        for f in Population._fields:
            h.update(getattr(m.population_, f).tobytes())
        return h.hexdigest()
    constant = digest()
    xcsf._jit.MAX_STATIC = 0
    print("same" if digest() == constant else "differ")
""")


def test_static_dimensions_stop_at_max_static():
    assert size(static(MAX_STATIC)) == MAX_STATIC and static(MAX_STATIC) == (0,) * MAX_STATIC
    assert static(MAX_STATIC + 1) == MAX_STATIC + 1 and size(MAX_STATIC + 1) == MAX_STATIC + 1
    # the largest block of the member update at the largest constant p fits the stack limit
    assert on_stack((MAX_STATIC, MAX_STATIC, 32)) and not on_stack((MAX_STATIC + 1, MAX_STATIC + 1, 32))
    assert 8 * MAX_STATIC * MAX_STATIC * 32 == STACK_ARRAY_BYTES


def test_work_arrays_of_constant_small_sizes_are_on_the_stack_and_others_on_the_heap():
    """The machine code of a function with a ``local_array``: no heap allocation (numba's
    ``NRT_MemInfo_alloc``) for sizes that are compile-time constants within the limit."""
    @numba.njit
    def block(pdim):
        a = local_array(size(pdim), 32)
        a[0, 0] = 1.0
        return a[0, 0]

    for dim, heap in ((static(4), False), (static(MAX_STATIC), False), (static(MAX_STATIC + 1), True)):
        assert block(dim) == 1.0
        code = block.inspect_llvm(block.signatures[-1])
        assert ("NRT_MemInfo_alloc" in code) == heap, (dim, heap)


def test_a_fit_of_200_columns_completes_and_run_time_sizes_give_the_same_model():
    proc = subprocess.run([sys.executable, "-c", CHILD], cwd=ROOT, env=ENV, capture_output=True,
                          text=True, timeout=600)
    assert proc.returncode == 0, f"child ended with {proc.returncode}: {proc.stderr[-2000:]}"
    assert proc.stdout.split() == ["wide", "ok", "same"], proc.stdout


def test_a_population_larger_than_memory_is_refused_before_anything_is_allocated(monkeypatch):
    import xcsf._validation as validation
    monkeypatch.setattr(validation, "physical_memory", lambda: 2 ** 30)   # a 1 GiB machine
    X = np.random.default_rng(0).random((5, 100))    # 6403 rows of 25,458 floats: 1.2 GiB
    model = XCSF(n_max=6400)
    with pytest.raises(ValueError, match=r"would need 1\.2 GiB .* more than this machine's 1\.0 GiB"):
        model.fit(X, X.sum(1))
    assert not hasattr(model, "population_") and not hasattr(model, "n_features_in_")
    XCSF(n_max=50, random_state=0).fit(X, X.sum(1), n_iter=5)     # a smaller one is not
