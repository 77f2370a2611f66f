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
