"""The fast kernels give exactly (bit for bit) what the generic code gives.

The written-out kernels (``xcsf/_unrolled.py``, generated for fixed condition dimension ``k`` and
prediction input length ``p``), the array-only prediction and update loops and the allocation-free
integer draw must reproduce the reference operations: any difference would change a fixed-seed
run. ``test_xcsf_estimator.py::test_compiled_kernels_equal_the_plain_python_path`` compares whole
runs, compiled against plain Python.
"""
import os
import subprocess
import sys
from pathlib import Path

import numba
import numpy as np
import pytest

from xcsf import XCSF, _unrolled_gen, learning
from xcsf._unrolled import lane_size, match_ellipsoid, update_members
from xcsf.conditions import ELLIPSOID, distance2, write_transform
from xcsf.evolution import draw_below
from xcsf.population import find_same_condition
from xcsf.rls import reset_gain, rls_update

ROOT = Path(__file__).resolve().parents[2]


def test_generated_kernels_are_up_to_date():
    assert _unrolled_gen.TARGET.read_text() == _unrolled_gen.source(), \
        "run: python -m xcsf._unrolled_gen"


@numba.njit
def _generic_match(center, stretch, transform, x, mset, d2buf, n):
    count = 0
    for i in range(n):
        d2 = distance2(x, center, stretch, transform, i, ELLIPSOID)
        d2buf[i] = d2
        if d2 < 1.0:
            mset[count] = i
            count += 1
    return count


def _conditions(rng, n, k):
    center = rng.random((n, k))
    stretch = 0.05 + rng.random((n, k)) * (0.3 + 0.1 * k)
    angle = rng.random((n, k * (k - 1) // 2)) * 2 * np.pi
    transform = np.empty((n, k, k))
    for i in range(n):
        write_transform(transform[i], stretch[i], angle[i], ELLIPSOID)
    return center, stretch, transform


@pytest.mark.parametrize("k", range(1, 10))
def test_written_out_matching_equals_the_generic_distance(k):
    rng = np.random.default_rng(k)
    n = 3000
    center, stretch, transform = _conditions(rng, n, k)
    matched = 0
    for _ in range(20):
        x = rng.random(k)
        m1, d1 = np.zeros(n, np.int64), np.zeros(n)
        m2, d2 = np.zeros(n, np.int64), np.zeros(n)
        c1 = _generic_match(center, stretch, transform, x, m1, d1, n)
        c2 = match_ellipsoid(center, transform, x, m2, d2, n)
        if k > _unrolled_gen.MAX_K:
            assert c2 == -1
            continue
        assert c1 == c2
        matched += c1
        np.testing.assert_array_equal(m1[:c1], m2[:c2])
        np.testing.assert_array_equal(d1, d2)
    assert matched > 0 or k > _unrolled_gen.MAX_K


@numba.njit
def _reference_members(weights, gain, center, error, set_size, experience, mset, n_match, x, inp,
                       target, classic, x0, beta, lam, delta, micro_total, pv):
    """The member loop of ``learning.update_kernel`` written with ``rls.rls_update``."""
    m, p = weights.shape[1], weights.shape[2]
    scratch = np.empty(4 * p + p * p)
    for a in range(n_match):
        i = mset[a]
        experience[i] += 1
        rate = max(1.0 / experience[i], beta)
        if classic:
            inp[0] = x0
            for j in range(x.shape[0]):
                inp[j + 1] = x[j] - center[i, j]
        for o in range(m):
            v = 0.0
            for j in range(p):
                v += weights[i, o, j] * inp[j]
            pv[a * m + o] = v
        rls_update(weights, gain, i, inp, target, lam, delta, scratch)
        err = 0.0
        for o in range(m):
            v = 0.0
            for j in range(p):
                v += weights[i, o, j] * inp[j]
            err += abs(target[o] - v)
        err /= m
        error[i] += rate * (err - error[i])
        set_size[i] += rate * (micro_total - set_size[i])


@pytest.mark.parametrize("p", range(2, 11))
@pytest.mark.parametrize("m", [1, 3])
@pytest.mark.parametrize("classic", [True, False])
def test_written_out_update_equals_rls_update(p, m, classic):
    rng = np.random.default_rng(100 * p + m)
    n = 100
    n_match = 75   # more than two blocks of _unrolled_gen.LANE members, the last one partial
    k = p - 1 if classic else 3
    weights = rng.normal(size=(n, m, p))
    gain = np.empty((n, p, p))
    for i in range(n):
        a = rng.normal(size=(p, p))
        g = a @ a.T + np.eye(p) * rng.uniform(0.1, 100)
        gain[i] = 0.5 * (g + g.T)   # exactly symmetric, as every gain matrix in a population is
    gain[7, 0, 0] = np.nan   # a degenerate gain matrix gets reset
    center = rng.random((n, k))
    error, set_size = rng.random(n), rng.random(n) * 30
    experience = rng.integers(0, 50, n)
    perm = rng.permutation(n)
    mset = np.concatenate([[7], perm[perm != 7][:n_match - 1]])
    x = rng.random(k)
    inp0 = np.concatenate([[1.0], rng.random(p - 1)])
    target = rng.normal(size=m)
    for lam in (1.0, 0.97):
        ref = [a.copy() for a in (weights, gain, error, set_size, experience)]
        new = [a.copy() for a in (weights, gain, error, set_size, experience)]
        inp_r, inp_n = inp0.copy(), inp0.copy()
        pv_r, pv_n = np.zeros(n_match * m), np.zeros(n_match * m)
        _reference_members(ref[0], ref[1], center, ref[2], ref[3], ref[4], mset, n_match, x, inp_r,
                           target, classic, 1.0, 0.1, lam, 1000.0, 55, pv_r)
        lane = np.full(lane_size(p), np.nan)
        done = update_members(new[0], new[1], center, new[2], new[3], new[4], mset, n_match, x,
                              inp_n, target, classic, 1.0, 0.1, lam, 1000.0, 55, lane, pv_n)
        assert done == (p <= _unrolled_gen.MAX_P and lam == 1.0)
        if done:
            for r, a in zip(ref, new):
                np.testing.assert_array_equal(r, a)
            np.testing.assert_array_equal(pv_r, pv_n)
            assert np.array_equal(ref[1][7], np.eye(p) * 1000.0)


def test_gain_matrices_stay_exactly_symmetric():
    """The written-out update reads only the upper triangle of each gain matrix: every writer must
    keep them symmetric bit for bit (RLS steps, resets, offspring, compaction)."""
    rng = np.random.default_rng(5)
    x = rng.random((3000, 3))
    y = np.stack([np.sin(2 * np.pi * x.sum(1)), x[:, 0] * x[:, 1]], axis=1)
    model = XCSF(n_max=300, compaction_iteration=2500, random_state=5).fit(x, y)
    gain = model.population_.gain[:model.n_macro_]
    assert np.array_equal(gain, np.swapaxes(gain, 1, 2))


@numba.njit
def _first_same_condition(center, stretch, angle, new):
    for j in range(new):
        if (np.array_equal(center[j], center[new]) and np.array_equal(stretch[j], stretch[new])
                and np.array_equal(angle[j], angle[new])):
            return j
    return -1


@pytest.mark.parametrize("k", [1, 2, 5])
def test_find_same_condition_finds_the_first_identical_row(k):
    """The blocked scan against a plain one. The rows are drawn from 60 conditions, half of them
    with one allele changed, so that rows share centre coordinates, whole centres and whole
    conditions."""
    rng = np.random.default_rng(k)
    n, n_ang = 1300, k * (k - 1) // 2
    pool = rng.integers(0, 3, (60, 2 * k + n_ang)) / 2.0
    rows = pool[rng.integers(0, 60, n)]
    for r in np.flatnonzero(rng.random(n) < 0.5):
        rows[r, rng.integers(0, rows.shape[1])] = rng.integers(0, 3) / 2.0
    center = np.asfortranarray(rows[:, :k])
    stretch = np.ascontiguousarray(rows[:, k:2 * k])
    angle = np.ascontiguousarray(rows[:, 2 * k:])
    found = 0
    for new in rng.integers(1, n, 300):
        expected = _first_same_condition(center, stretch, angle, new)
        assert find_same_condition(center, stretch, angle, new) == expected
        found += expected >= 0
    assert 0 < found < 300


@numba.njit
def _draws(rng, ns):
    out = np.empty(ns.shape[0], np.int64)
    for i in range(ns.shape[0]):
        out[i] = draw_below(rng, ns[i])
    return out


@numba.njit
def _integers(rng, ns):
    out = np.empty(ns.shape[0], np.int64)
    for i in range(ns.shape[0]):
        out[i] = rng.integers(0, ns[i])
    return out


def test_draw_below_is_generator_integers():
    g = np.random.default_rng(3)
    ns = g.permutation(np.concatenate([
        g.integers(1, 5, 3000), g.integers(1, 10**6, 3000),
        [1, 1, 2**32 - 1, 2**32, 2**32 + 1, 2**40, 2**62], g.integers(1, 2**63 - 1, 300)]))
    a, b = np.random.default_rng(1), np.random.default_rng(1)
    np.testing.assert_array_equal(_draws(a, ns), _integers(b, ns))
    assert a.random() == b.random()   # same bits consumed
    # plain Python: the estimator's range (micro-classifier counts) agrees with numpy too
    small = g.integers(1, 10**6, 3000)
    a, b = np.random.default_rng(2), np.random.default_rng(2)
    np.testing.assert_array_equal(_draws(a, small), [b.integers(0, n) for n in small])


def test_array_kernels_equal_the_population_kernels_on_a_trained_model():
    """system_prediction and predict on a trained population against a plain numpy recomputation."""
    rng = np.random.default_rng(4)
    x = rng.random((8000, 3))
    y = np.sin(2 * np.pi * x.sum(1))
    model = XCSF(n_max=600, random_state=4).fit(x, y)
    pop, prm = model.population_, model.params_
    xt = rng.random((200, 3))
    pred = model.predict(xt)
    for r in range(len(xt)):
        members = model.match_set(xt[r])
        c = (xt[r] - model.condition_low_) / model.condition_scale_
        inp = np.concatenate([np.full((len(members), 1), prm.x0), c - pop.center[members]], axis=1)
        f = pop.fitness[members]
        v = np.einsum("ij,ij->i", pop.weights[members, 0], inp)
        np.testing.assert_allclose(pred[r], (f * v).sum() / f.sum(), rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("separated", [False, True])
def test_the_update_gives_the_system_prediction_of_prediction_kernel(separated):
    """Learning takes the system prediction from the update (members' predictions on the way,
    then combine_predictions); predict() uses prediction_kernel. The same numbers, bit for bit,
    also where every fitness is zero (the plain mean)."""
    rng = np.random.default_rng(6)
    x = rng.random((4000, 3))
    y = np.stack([np.sin(2 * np.pi * x.sum(1)), x[:, 0] - x[:, 2]], axis=1)
    ctx = rng.random((4000, 2)) if separated else None
    model = XCSF(n_max=400, random_state=6).fit(x, y, context=ctx)
    prm = model.params_
    p, m = model.population_.weights.shape[2], 2
    cap = model.population_.center.shape[0]
    for r in range(60):
        c = ctx[r] if separated else x[r]
        mset = model.match_set(c)
        cond = (c - model.condition_low_) / model.condition_scale_
        phi = np.concatenate([[prm.x0], x[r]]) if separated else np.zeros(p)
        pop = type(model.population_)(*[a.copy(order="K") for a in model.population_])
        if r % 10 == 0:
            pop.fitness[:] = 0.0
        expected, got = np.empty(m), np.empty(m)
        learning.system_prediction(pop, prm, mset, len(mset), cond, phi, expected, np.empty(p))
        learning.update_set(pop, prm, mset, len(mset), cond, phi, y[r], got, np.empty(p),
                            np.empty(4 * p + p * p), np.empty(cap), np.empty(lane_size(p)),
                            np.empty(cap * m))
        np.testing.assert_array_equal(expected, got)


@pytest.mark.parametrize("problem", ["sin3", "lin5"])
def test_compiled_equals_plain_python_in_classic_mode(problem):
    """A fixed-seed classic run (k = 3 or 5, p = 4 or 6, m = 1 or 3), compiled and as plain
    Python (NUMBA_DISABLE_JIT=1): the same population, bit for bit."""
    script = (
        "import sys, numpy as np; sys.path.insert(0, 'benchmarks'); import problems\n"
        "from xcsf import XCSF\n"
        f"x, y, xt, yt = problems.make_data('{problem}', 500, 0)\n"
        "m = XCSF(n_max=40, eps0=0.01, random_state=0).fit(x, y, n_iter=500)\n"
        "np.savez(sys.argv[1], pred=m.predict(xt[:50]), "
        "**{f: getattr(m.population_, f) for f in m.population_._fields})\n")
    out = {}
    for jit in ("0", "1"):
        path = Path(__import__("tempfile").mkdtemp()) / f"pop{jit}.npz"
        env = dict(os.environ, NUMBA_DISABLE_JIT=jit, PYTHONPATH=str(ROOT))
        subprocess.run([sys.executable, "-c", script, str(path)], check=True, env=env, cwd=ROOT,
                       timeout=600)
        out[jit] = dict(np.load(path))
    for f in out["0"]:
        np.testing.assert_array_equal(out["0"][f], out["1"][f], err_msg=f)
