"""The controllers on maps of any shape (M, d, n): d = 2 or 3 hand dimensions, n joints. Each
compiled kernel against its numpy / LAPACK statement (``reference_control``); the paper's (M, 2, 3)
keeps its closed forms (``test_control.py``)."""
import numpy as np
import pytest

from tests.control._arms import make_controller
from tests.control.reference_control import reference_pinv, reference_transpose, reference_zero

SHAPES = [(5, 3, 4), (6, 3, 7), (4, 2, 5), (3, 2, 2), (5, 3, 3), (1, 3, 1)]


def case(shape, seed=0):
    rng = np.random.default_rng(seed)
    M, d, n = shape
    J = rng.normal(size=shape)
    num = rng.integers(1, 6, size=M).astype(float)
    fit = rng.uniform(0.1, 1.0, size=M)
    ranges = np.stack([rng.uniform(-90, -10, n), rng.uniform(10, 120, n)], axis=1)
    posture = rng.uniform(ranges[:, 0], ranges[:, 1])
    hand, goal = rng.normal(size=d), rng.normal(size=d)
    return J, num, fit, ranges, posture, hand, goal


@pytest.mark.parametrize("shape", SHAPES)
def test_pinv_matches_numpy(shape):
    J, num, fit, ranges, posture, hand, goal = case(shape)
    for damping, gain in ((0.05, 2.0), (0.0, 2.0), (0.05, 0.0)):
        ctl = make_controller("pinv", damping=damping, null_gain=gain, joint_ranges_deg=ranges)
        got = ctl.raw_command(J, num, fit, posture, hand, goal)
        want = np.degrees(reference_pinv(J, fit, posture, goal - hand, damping, gain, ranges))
        np.testing.assert_allclose(got, want, rtol=1e-9, atol=1e-9)
        u = ctl(J, num, fit, posture, hand, goal)
        assert u.shape == (shape[2],) and np.linalg.norm(u) == pytest.approx(1.8)


@pytest.mark.parametrize("shape", SHAPES)
def test_transpose_matches_the_literal_iteration(shape):
    J, num, fit, ranges, posture, hand, goal = case(shape, 1)
    J = J * 0.5  # inside the iteration's convergence for rate 0.05
    got = make_controller("transpose").raw_command(J, num, fit, posture, hand, goal)
    want = np.degrees(reference_transpose(J, num, goal - hand, 0.05, 100))
    np.testing.assert_allclose(got, want, rtol=1e-10, atol=1e-12)


@pytest.mark.parametrize("shape", [(5, 3, 4), (4, 2, 3)])
def test_zero_joint_solves_the_square_system_turn_by_turn(shape):
    J, num, fit, ranges, posture, hand, goal = case(shape, 2)
    ctl = make_controller("zero")
    n = shape[2]
    for turn in range(n + 1):
        got = ctl.raw_command(J, num, fit, posture, hand, goal)
        want = np.degrees(reference_zero(J, num, goal - hand, turn % n))
        np.testing.assert_allclose(got, want, rtol=1e-9, atol=1e-12)
        assert got[turn % n] == 0.0


@pytest.mark.parametrize("shape", [(5, 3, 3), (4, 2, 2)])
def test_zero_joint_solves_a_square_arm_directly(shape):
    """n = d joints: nothing to freeze, each classifier's square system is solved as it is."""
    J, num, fit, ranges, posture, hand, goal = case(shape, 3)
    ctl = make_controller("zero")
    for _ in range(2):
        got = ctl.raw_command(J, num, fit, posture, hand, goal)
        np.testing.assert_allclose(got, np.degrees(reference_zero(J, num, goal - hand, -1)), rtol=1e-9, atol=1e-12)
        assert np.all(got != 0)


@pytest.mark.parametrize("shape", [(5, 3, 7), (4, 2, 5), (3, 3, 2), (2, 2, 1)])
def test_zero_joint_is_refused_where_it_is_not_defined(shape):
    J, num, fit, ranges, posture, hand, goal = case(shape)
    with pytest.raises(ValueError, match=f"n = d \\+ 1.*n={shape[2]} joints and d={shape[1]}.*'transpose' or 'pinv'"):
        make_controller("zero")(J, num, fit, posture, hand, goal)


@pytest.mark.parametrize("name, extra", [
    ("transpose", {}), ("pinv", {}), ("zero", {}), ("transpose", {"locked_joints": (1,)}),
    ("pinv", {"locked_joints": (3,)}), ("zero", {"locked_joints": (2,)}), ("pinv", {"secondary": "none"}),
    ("pinv", {"secondary": "posture", "posture_goal_deg": [10.0, 0.0, 100.0, -20.0]}),
    ("pinv", {"secondary": "posture", "posture_goal_deg": [10.0, 0.0, 100.0, -20.0], "locked_joints": (0, 2)}),
])
def test_batched_commands_equal_one_call_per_episode(name, extra):
    """Also with a secondary goal and with locked joints (the zero-joint method with joint 2 locked
    solves the remaining 3x3 systems directly)."""
    rng = np.random.default_rng(5)
    sizes = [3, 0, 5, 1]
    J = rng.normal(size=(sum(sizes), 3, 4)) * 0.5
    num = rng.integers(1, 4, size=len(J)).astype(float)
    fit = rng.uniform(0.1, 1, size=len(J))
    offsets = np.concatenate([[0], np.cumsum(sizes)])
    ranges = np.array([[-90.0, 90.0], [-40, 120], [0, 145], [-70, 70]])
    P = rng.uniform(ranges[:, 0], ranges[:, 1], size=(4, 4))
    H, G = rng.normal(size=(4, 3)), rng.normal(size=(4, 3))
    kw = dict({"joint_ranges_deg": ranges} if name == "pinv" else {}, **extra)
    batch = make_controller(name, **kw)
    u, has = batch.commands(J, num, fit, offsets, P, H, G)
    assert has.tolist() == [True, False, True, True] and u.shape == (4, 4)
    assert np.all(u[:, list(extra.get("locked_joints", ()))] == 0.0) and np.any(u)
    one = make_controller(name, **kw)
    for a in range(4):
        sl = slice(offsets[a], offsets[a + 1])
        if has[a]:
            if name == "zero":  # the batch advanced the turn once for every episode
                one.turn = 0
            np.testing.assert_array_equal(u[a], one(J[sl], num[sl], fit[sl], P[a], H[a], G[a]))
        else:
            assert not u[a].any()


def test_pinv_needs_the_arms_ranges():
    J, num, fit, ranges, posture, hand, goal = case((4, 3, 7))
    with pytest.raises(ValueError, match="maps 7 joints but joint_ranges_deg has 3"):
        make_controller("pinv")(J, num, fit, posture, hand, goal)


# ---- the n-d kernels without LAPACK: the zero-joint solves and the transpose doubling ------------

ZERO_SHAPES = [(2, 2), (2, 3), (3, 3), (3, 4)]  # (d, n): n = d (nothing frozen) or d + 1


def singular_members(rng, M, d, n):
    """M maps of d x n, about one in five singular in every frozen block: exactly rank-deficient
    (a row twice another, a zero column, all zero) or parallel rows up to 1e-14; the others
    well-conditioned, their sizes spread over 1e-2 .. 1e2."""
    J = rng.normal(size=(M, d, n)) * 10.0 ** rng.uniform(-2, 2, (M, 1, 1))
    for i in range(0, M, 5):
        kind = (i // 5) % 4
        if kind == 0:
            J[i, 1] = 2.0 * J[i, 0]
        elif kind == 1:
            J[i] = 0.0
        elif kind == 2:
            J[i, 1] = -0.5 * J[i, 0] + 1e-14 * rng.normal(size=n)
        else:
            J[i, :, :] = J[i, :1, :] * rng.normal(size=(d, 1))  # rank 1
    return J


def zero_cases(seed=0, trials=40):
    rng = np.random.default_rng(seed)
    for d, n in ZERO_SHAPES:
        for _ in range(trials):
            M = int(rng.integers(1, 40))
            J = singular_members(rng, M, d, n)
            num = rng.integers(0, 6, M).astype(float)  # zero numerosities among them
            num[0] = max(num[0], 1.0)
            for zero in ([-1] if n == d else range(n)):
                yield J, num, rng.normal(size=d), zero


def test_zero_joint_nd_matches_a_solve_per_classifier():
    """Cramer's rule (and the pivoted elimination) against np.linalg.solve per classifier and the
    weighted mean (``reference_zero``), singular members skipped by the same rule, to 1e-12."""
    from control import _kernels as k

    worst, cases = 0.0, 0
    for J, num, d, zero in zero_cases():
        want = reference_zero(J, num, d, zero)
        size = max(np.linalg.norm(want), 1e-300)
        for pivoted in (False, True):
            got = k.zero_joint_nd(J, num, d, zero, 1e-9, pivoted)
            assert got.shape == want.shape
            if zero >= 0:
                assert got[zero] == 0.0
            worst = max(worst, np.linalg.norm(got - want) / size)
        cases += 1
    assert cases > 300 and worst < 1e-12, worst


@pytest.mark.parametrize("d", [1, 4, 5])
def test_zero_joint_nd_any_other_d_by_pivoted_elimination(d):
    from control import _kernels as k

    rng = np.random.default_rng(d)
    for n, zero in ((d, -1), (d + 1, 0), (d + 1, d)):
        J = singular_members(rng, 30, d, n) if d > 1 else rng.normal(size=(30, 1, n))
        J[3] = 0.0
        num = rng.integers(1, 6, 30).astype(float)
        dv = rng.normal(size=d)
        want = reference_zero(J, num, dv, zero)
        np.testing.assert_allclose(k.zero_joint_nd(J, num, dv, zero, 1e-9), want, rtol=1e-12,
                                   atol=1e-12 * np.abs(want).max())


def test_zero_joint_nd_on_the_paper_shape_is_the_paper_kernel():
    from control import _kernels as k

    rng = np.random.default_rng(7)
    for _ in range(50):
        M = int(rng.integers(1, 30))
        J, num, d = singular_members(rng, M, 2, 3), rng.integers(1, 6, M).astype(float), rng.normal(size=2)
        for zero in range(3):
            assert np.array_equal(k.zero_joint_nd(J, num, d, zero, 1e-9), k.zero_joint(J, num, d, zero, 1e-9))


def test_zero_joint_nd_without_a_usable_member():
    """All singular, all of zero weight, or no member at all: a zero command, as the reference's."""
    from control import _kernels as k

    d = np.array([0.3, -0.2, 0.1])
    for J, num in ((np.zeros((4, 3, 4)), np.ones(4)), (np.ones((3, 3, 4)), np.ones(3)),
                   (np.random.default_rng(0).normal(size=(3, 3, 4)), np.zeros(3)), (np.zeros((0, 3, 4)), np.zeros(0))):
        for zero in (0, 3):
            got = k.zero_joint_nd(J, num, d, zero, 1e-9)
            assert got.shape == (4,) and not got.any()
            assert not reference_zero(J, num, d, zero).any()
    with pytest.raises(ValueError, match="square systems"):
        k.zero_joint_nd(np.ones((2, 3, 5)), np.ones(2), d, 0, 1e-9)


def transpose_maps(rng, M, d, n, rate):
    """M maps of d x n: well-conditioned; ill-conditioned (singular values spread to 1e-8, or rows
    parallel up to 1e-10); exactly singular (rank 1, zero); and maps whose largest rate * sigma^2
    lies near 2 (below, at, just above, where the iterates grow by |1 - rate sigma^2|^k)."""
    out = []
    for i in range(M):
        kind = i % 6
        if kind == 0:
            out.append(rng.normal(size=(d, n)) * 0.5)
            continue
        U, _ = np.linalg.qr(rng.normal(size=(d, d)))
        V, _ = np.linalg.qr(rng.normal(size=(n, n)))
        k = min(d, n)
        s = np.sort(rng.uniform(0.2, 1.2, k))[::-1]
        if kind == 1:
            s = s * 10.0 ** np.linspace(0, -8, k)
        elif kind == 2:
            s[1:] *= 1e-10
        elif kind == 3:
            s[1:] = 0.0
            s[0] *= rng.integers(0, 2)
        else:
            s[0] = np.sqrt(rng.choice([1.9, 1.999, 2.0, 2.001, 2.05, 2.5]) / rate)
        out.append(U[:, :k] @ np.diag(s) @ V[:, :k].T)
    return np.array(out).reshape(M, d, n)


def assert_iterates_agree(got, want, rtol, terms=None):
    """Row by row to ``rtol`` of the row's size where the literal loop is finite; non-finite where
    it is not (a divergent iteration past the float range: the controller's step is then zero).
    ``terms`` (M,): with the iteration count, the size of the series' terms (``rate |W^T d|``),
    whose rounding is all that is left where the series cancels (rate sigma^2 = 2 exactly, an even
    count: n terms of +-1 in that direction, the row's true value 0)."""
    finite = np.isfinite(want).all(axis=1)
    assert np.array_equal(np.isfinite(got).all(axis=1), finite)
    err = np.linalg.norm(got[finite] - want[finite], axis=1)
    size = np.linalg.norm(want[finite], axis=1)
    floor = 0.0 if terms is None else 1e-14 * terms[finite]
    assert np.all(err <= rtol * size + floor + 1e-300), np.max(err / np.where(size > 0, size, 1))


@pytest.mark.parametrize("d", [2, 3])
@pytest.mark.parametrize("n", range(1, 8))
def test_transpose_nd_iterates_equal_the_literal_loop(d, n):
    """Per classifier, closed forms and the general d x d doubling, against ``iterate_reference``,
    for iteration counts of every bit pattern, including ill-conditioned and divergent maps."""
    from control import TransposeInverse
    from control import _kernels as k
    from control.inverse import _doubling_bits

    rng = np.random.default_rng(10 * d + n)
    for rate in (0.05, 0.3):
        J = transpose_maps(rng, 36, d, n, rate)
        dv = rng.normal(size=d)
        for iterations in (1, 2, 3, 64, 100, 101, 255):
            want = TransposeInverse.iterate_reference(J, dv, rate, iterations)
            terms = iterations * rate * np.linalg.norm(np.einsum("mij,i->mj", J, dv), axis=1)
            for general in (False, True):
                got = k.transpose_nd_iterates(J, 1.0, dv, rate, _doubling_bits(iterations), general)
                assert got.shape == (36, n)
                assert_iterates_agree(got, want, 1e-10, terms)
            assert_iterates_agree(TransposeInverse.iterate(J, dv, rate, iterations), want, 1e-10, terms)


def test_transpose_nd_past_the_float_range_gives_no_step():
    """rate sigma^2 = 1e6: the loop overflows (NaN), the closed form too; both commands are zero."""
    from control import TransposeInverse
    from tests.control.reference_control import ReferenceTranspose

    J = np.zeros((2, 3, 4))
    J[0, 0, 0] = np.sqrt(1e6 / 0.05)
    J[1] = np.random.default_rng(0).normal(size=(3, 4)) * 0.5
    d = np.array([0.3, -0.2, 0.1])
    want = TransposeInverse.iterate_reference(J, d, 0.05, 100)
    got = TransposeInverse.iterate(J, d, 0.05, 100)
    assert not np.isfinite(want[0]).all() and not np.isfinite(got[0]).all()
    assert np.allclose(got[1], want[1], rtol=1e-10)
    args = (J, np.ones(2), np.ones(2), np.zeros(4), np.zeros(3), d)
    assert not TransposeInverse()(*args).any() and not ReferenceTranspose()(*args).any()


def test_transpose_nd_mean_and_batch_equal_the_literal_loop():
    """The weighted mean (``transpose_nd``) and its batch against ``reference_transpose``, with zero
    numerosities among the members; d = 2 maps of 3 joints give the paper kernel's bits."""
    from control import _kernels as k
    from control.inverse import _doubling_bits

    rng = np.random.default_rng(3)
    bits = _doubling_bits(100)
    for d in (2, 3):
        for n in range(1, 8):
            J = transpose_maps(rng, 30, d, n, 0.05)
            num = rng.integers(0, 5, 30).astype(float)
            num[0] = 1.0
            dv = rng.normal(size=d)
            want = reference_transpose(J, num, dv, 0.05, 100)
            got = k.transpose_nd(J, num, 1.0, dv, 0.05, bits)
            assert np.linalg.norm(got - want) <= 1e-10 * np.linalg.norm(want)
            if (d, n) == (2, 3):
                assert np.array_equal(got, k.transpose(J, num, 1.0, dv, 0.05, bits))
                assert np.array_equal(k.transpose_nd_iterates(J, 1.0, dv, 0.05, bits),
                                      k.transpose_iterates(J, 1.0, dv, 0.05, bits))
    # the batch: an empty match set (no model) and one of zero weights (refused) beside real ones
    J = transpose_maps(rng, 9, 3, 4, 0.05)
    num = np.array([1.0, 2, 3, 0, 0, 1, 1, 2, 0])
    offsets = np.array([0, 3, 3, 5, 9])
    D = rng.normal(size=(4, 3))
    u, status = k.transpose_nd_batch(J, num, offsets, D, 1.0, 0.05, bits, True, 1.8, False, 0.0)
    assert status.tolist() == [k.HAS_MODEL, k.NO_MODEL, k.BAD_WEIGHTS, k.HAS_MODEL]
    assert not u[1].any() and not u[2].any()
    for a in (0, 3):
        sl = slice(offsets[a], offsets[a + 1])
        want = np.degrees(reference_transpose(J[sl], num[sl], D[a], 0.05, 100))
        np.testing.assert_allclose(u[a], want * 1.8 / np.linalg.norm(want), rtol=1e-10)
