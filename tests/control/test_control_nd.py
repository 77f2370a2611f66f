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
