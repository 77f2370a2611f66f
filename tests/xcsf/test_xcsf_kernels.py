"""The compiled kernels give exactly (bit for bit) what the plain formulation gives.

The kernels are compiled for the model's condition dimension ``k`` and prediction input length
``p`` as compile-time constants (``xcsf._jit.static`` / ``size``): LLVM then unrolls and
vectorises their loops, which must not change a single bit (no reassociation, no fused
multiply-add). The blocked RLS update of the match set must equal one ``rls_update`` per member,
the array-only prediction and update loops and the allocation-free integer draw must reproduce
the reference operations: any difference would change a fixed-seed run.
``test_xcsf_estimator.py::test_compiled_kernels_equal_the_plain_python_path`` compares whole
runs, compiled against plain Python.
"""
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numba
import numpy as np
import pytest

from xcsf import XCSF, learning
from xcsf._jit import dependency_digest, size, static
from xcsf.conditions import ELLIPSOID, distance2, write_transform
from xcsf.evolution import draw_below
from xcsf.population import find_same_condition
from xcsf.rls import rls_update

ROOT = Path(__file__).resolve().parents[2]


@numba.njit
def _runtime_k_match(center, stretch, transform, x, mset, d2buf, n):
    """Matching with ``k`` a run-time value (``x.shape[0]``): loops LLVM cannot unroll."""
    k = x.shape[0]
    count = 0
    for i in range(n):
        d2 = distance2(x, center, stretch, transform, i, ELLIPSOID, k)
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
    return center, stretch, angle, transform


@pytest.mark.parametrize("k", range(1, 10))
def test_matching_with_constant_k_equals_the_run_time_k_distance(k):
    """``learning.match`` (k a compile-time constant, vectorised across classifiers, centres and
    transforms classifier-fastest) against the per-classifier loop with a run-time ``k``."""
    from xcsf.population import Params, allocate
    rng = np.random.default_rng(k)
    n = 3000
    center, stretch, angle, transform = _conditions(rng, n, k)
    prm = Params(**{f: 0 for f in Params._fields})._replace(kind=ELLIPSOID)
    pop = allocate(n - 3, k, angle.shape[1], 1, k + 1)
    pop.center[:] = center
    pop.stretch[:] = stretch
    pop.angle[:] = angle
    pop.transform[:] = transform
    pop.meta[0] = n
    matched = 0
    for _ in range(20):
        x = rng.random(k)
        m1, d1 = np.zeros(n, np.int64), np.zeros(n)
        c1 = _runtime_k_match(center, stretch, transform, x, m1, d1, n)
        d2 = np.zeros(n)
        learning.distances(pop, prm, x, d2)
        np.testing.assert_array_equal(d1, d2)
        wi, wf = np.zeros(2 * n, np.int64), np.full(2 * n, np.nan)
        members = learning.match_set(pop, prm, x, wi, wf)   # wf[:n]: the distances of match()
        np.testing.assert_array_equal(d1, wf[:n])
        if c1:
            np.testing.assert_array_equal(m1[:c1], members)
        matched += c1
    assert matched > 0


@numba.njit
def _plain_rls_update(weights, gains, c, phi, target, lam, delta):
    """One RLS step in Joseph form, one classifier, the loops as the formulas read (the form
    ``rls.rls_update`` had before the blocked kernels), with its own order of operations."""
    m, p = weights.shape[1], weights.shape[2]
    g_phi, k, phi_g, left_phi = np.empty(p), np.empty(p), np.empty(p), np.empty(p)
    left = np.empty((p, p))
    denom = lam
    for i in range(p):
        acc = 0.0
        acc2 = 0.0
        for j in range(p):
            acc += gains[c, i, j] * phi[j]
            acc2 += phi[j] * gains[c, j, i]
        g_phi[i] = acc
        phi_g[i] = acc2
        denom += phi[i] * acc
    for i in range(p):
        k[i] = g_phi[i] / denom
    for o in range(m):
        err = target[o]
        for j in range(p):
            err -= weights[c, o, j] * phi[j]
        for j in range(p):
            weights[c, o, j] += k[j] * err
    for i in range(p):
        for j in range(p):
            left[i, j] = gains[c, i, j] - k[i] * phi_g[j]
    for i in range(p):
        acc = 0.0
        for r in range(p):
            acc += left[i, r] * phi[r]
        left_phi[i] = acc
    healthy = True
    for i in range(p):
        for j in range(i, p):
            a = left[i, j] - left_phi[i] * k[j]
            b = left[j, i] - left_phi[j] * k[i]
            v = 0.5 * (a + b) / lam + k[i] * k[j]
            if not np.isfinite(v):
                healthy = False
            gains[c, i, j] = v
            gains[c, j, i] = v
        if not gains[c, i, i] > 0.0:
            healthy = False
    if not healthy:
        for i in range(p):
            for j in range(p):
                gains[c, i, j] = 0.0
            gains[c, i, i] = delta


@numba.njit
def _reference_members(weights, gain, center, error, set_size, experience, mset, n_match, x, inp,
                       target, classic, x0, beta, lam, delta, micro_total, pv):
    """The update of the match-set members as the algorithm reads: one plain RLS step per member
    (``p`` a run-time value)."""
    m, p = weights.shape[1], weights.shape[2]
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
        _plain_rls_update(weights, gain, i, inp, target, lam, delta)
        err = 0.0
        for o in range(m):
            v = 0.0
            for j in range(p):
                v += weights[i, o, j] * inp[j]
            err += abs(target[o] - v)
        err /= m
        error[i] += rate * (err - error[i])
        set_size[i] += rate * (micro_total - set_size[i])


@numba.njit
def _blocked_members(weights, gain, center, error, set_size, experience, mset, n_match, x, inp,
                     target, classic, x0, beta, lam, delta, micro_total, pv, kdim, pdim):
    return learning.update_members(weights, gain, center, error, set_size, experience, mset,
                                   n_match, x, inp, target, classic, x0, beta, lam, delta,
                                   micro_total, pv, size(kdim), size(pdim))


#: each p compiles its own unrolled update (about 10 s in CI): the shapes the project runs (p = 3
#: to 8: the functions, the paper's and the 3-D arms, lin5), the smallest, and one beyond
BLOCKED_P = (2, 3, 4, 5, 6, 8, 10)


@pytest.mark.parametrize("p", BLOCKED_P)
@pytest.mark.parametrize("m", [1, 3])
@pytest.mark.parametrize("classic", [True, False])
def test_blocked_update_equals_one_rls_update_per_member(p, m, classic):
    rng = np.random.default_rng(100 * p + m)
    n = 100
    n_match = 75   # more than two blocks of learning.BLOCK members, the last one partial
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
        all_ok = _blocked_members(new[0], new[1], center, new[2], new[3], new[4], mset, n_match,
                                  x, inp_n, target, classic, 1.0, 0.1, lam, 1000.0, 55, pv_n,
                                  static(k), static(p))
        assert not all_ok   # member 7's gain was reset
        for r, a in zip(ref, new):
            np.testing.assert_array_equal(r, a)
        np.testing.assert_array_equal(pv_r, pv_n)
        assert np.array_equal(ref[1][7], np.eye(p) * 1000.0)


def test_rls_update_of_one_classifier_equals_the_plain_step():
    rng = np.random.default_rng(9)
    for p, lam in ((2, 1.0), (4, 0.97), (7, 1.0)):
        a = rng.normal(size=(p, p))
        gain = (a @ a.T + np.eye(p))[None]
        gain = 0.5 * (gain + np.swapaxes(gain, 1, 2))
        weights = rng.normal(size=(1, 3, p))
        ref_w, ref_g = weights.copy(), gain.copy()
        for _ in range(50):
            phi, target = rng.normal(size=p), rng.normal(size=3)
            rls_update(weights, gain, 0, phi, target, lam, 1000.0, np.empty(4 * p + p * p))
            _plain_rls_update(ref_w, ref_g, 0, phi, target, lam, 1000.0)
        np.testing.assert_array_equal(weights, ref_w)
        np.testing.assert_array_equal(gain, ref_g)


def test_rls_update_is_the_joseph_form_formula():
    """``rls_update`` (a block of one) against the Joseph-form RLS written with numpy matrices."""
    rng = np.random.default_rng(8)
    for p, lam in ((3, 1.0), (5, 0.98)):
        a = rng.normal(size=(p, p))
        gain = (a @ a.T + np.eye(p))[None]
        gain = 0.5 * (gain + np.swapaxes(gain, 1, 2))
        weights = rng.normal(size=(1, 2, p))
        phi, target = rng.normal(size=p), rng.normal(size=2)
        P, W = gain[0].copy(), weights[0].copy()
        kv = P @ phi / (lam + phi @ P @ phi)
        W += np.outer(target - W @ phi, kv)
        left = (np.eye(p) - np.outer(kv, phi)) @ P
        P_new = (left @ (np.eye(p) - np.outer(phi, kv))) / lam + np.outer(kv, kv)
        rls_update(weights, gain, 0, phi, target, lam, 1000.0, np.empty(4 * p + p * p))
        np.testing.assert_allclose(weights[0], W, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(gain[0], 0.5 * (P_new + P_new.T), rtol=1e-10, atol=1e-12)
        assert np.array_equal(gain[0], gain[0].T)


def test_gain_matrices_stay_exactly_symmetric():
    """The blocked update reads only the upper triangle of each gain matrix: every writer must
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


@numba.njit
def _system_prediction(pop, prm, mset, n_match, x, phi, out, inp, kdim, pdim):
    learning.system_prediction(pop, prm, mset, n_match, x, phi, out, inp, size(kdim), size(pdim))


@numba.njit
def _update_set(pop, prm, mset, n_match, x, phi, target, out, inp, kappa, pv, kdim, pdim):
    learning.update_set(pop, prm, mset, n_match, x, phi, target, out, inp, kappa, pv,
                        size(kdim), size(pdim))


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
        kd, pd = static(len(cond)), static(p)
        _system_prediction(pop, prm, mset, len(mset), cond, phi, expected, np.empty(p), kd, pd)
        _update_set(pop, prm, mset, len(mset), cond, phi, y[r], got, np.empty(p), np.empty(cap),
                    np.empty(cap * m), kd, pd)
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


_DISTANCE_SCRIPT = """
import logging, sys
import numpy as np
logging.basicConfig(level=logging.INFO, stream=sys.stdout, format="%(message)s")
from xcsf import learning
from xcsf.population import Params, allocate
pop = allocate(10, 2, 1, 1, 3)
pop.meta[0] = 1
pop.transform[0] = 2.0 * np.eye(2)
prm = Params(**{f: 0 for f in Params._fields})
out = np.zeros(13)
learning.distances(pop, prm, np.array([0.25, 0.0]), out)
print("d2", out[0])
"""


def test_the_numba_cache_follows_edits_of_imported_modules(tmp_path):
    """A cached kernel is recompiled when a module it imports changes (here ``learning``'s
    kernel after an edit of ``conditions.ellipsoid_distance2``): numba alone keys a cache entry on the
    function's own file and would run the old code. An edit elsewhere (``io.py``, which no kernel
    imports) keeps the cache."""
    pkg = tmp_path / "xcsf"
    shutil.copytree(ROOT / "xcsf", pkg, ignore=shutil.ignore_patterns("__pycache__"))
    env = {k: v for k, v in os.environ.items() if not k.startswith("NUMBA_")}
    env["PYTHONPATH"] = str(tmp_path)

    def run():
        out = subprocess.run([sys.executable, "-c", _DISTANCE_SCRIPT], env=env, cwd=tmp_path,
                             capture_output=True, text=True, timeout=600, check=True).stdout
        return "compiling" in out, float(out.split("d2")[-1])

    assert run() == (True, 0.25)
    assert run() == (False, 0.25)          # from the cache
    src = (pkg / "conditions.py").read_text()
    edited = src.replace("        d2 += z * z\n    return d2\n", "        d2 += z * z\n    return 2.0 * d2\n")
    assert edited.count("2.0 * d2") == 1
    assert edited != src
    (pkg / "conditions.py").write_text(edited)
    assert run() == (True, 0.5)            # recompiled with the new distance2
    with open(pkg / "io.py", "a") as f:
        f.write("\n# an edit no kernel depends on\n")
    assert run() == (False, 0.5)


def test_dependency_digest_covers_the_imported_modules(tmp_path):
    pkg = tmp_path / "xcsf"
    shutil.copytree(ROOT / "xcsf", pkg, ignore=shutil.ignore_patterns("__pycache__"))
    before = {m: dependency_digest(pkg / f"{m}.py") for m in ("learning", "evolution", "rls")}
    with open(pkg / "population.py", "a") as f:
        f.write("\n# edited\n")
    after = {m: dependency_digest(pkg / f"{m}.py") for m in before}
    assert after["learning"] != before["learning"]     # learning imports population
    assert after["evolution"] != before["evolution"]   # so does evolution
    assert after["rls"] == before["rls"]               # rls does not
