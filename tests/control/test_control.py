import itertools

import numpy as np
import pytest

from control import (
    NoLocalModel,
    OracleInverse,
    PseudoInverse,
    TransposeInverse,
    ZeroJointInverse,
    step_direction,
)
from control.methods import METHODS
from tasks.metrics import path_efficiency
from tests.control._arms import PAPER_RANGES as RANGES
from tests.control._arms import make_controller
from tests.control.reference_control import reference_pinv, reference_zero

#: control's methods on forward maps (inverse-xcsf takes inverse maps: test_direct_inverse)
CONTROL_METHODS = [n for n, m in METHODS.items() if m.model_kind != "inverse"]

LIMBS = np.array([1.4, 1.4, 0.8])


def fk(q_deg):
    a = np.cumsum(np.radians(q_deg))
    return np.array([LIMBS @ np.cos(a), LIMBS @ np.sin(a)])


def jac(q_deg):
    """Analytic Jacobian, hand units per radian: column k sums the limbs from joint k outward."""
    a = np.cumsum(np.radians(q_deg))
    xs, ys = LIMBS * np.cos(a), LIMBS * np.sin(a)
    return np.array([-np.cumsum(ys[::-1])[::-1], np.cumsum(xs[::-1])[::-1]])


def test_jacobian_helper_matches_finite_differences():
    q = np.array([20.0, 70.0, 40.0])
    h = 1e-6
    num = np.stack([(fk(q + np.degrees(h) * e) - fk(q - np.degrees(h) * e)) / (2 * h) for e in np.eye(3)], 1)
    assert np.allclose(jac(q), num, atol=1e-6)


def match_set(q, m=4, seed=0):
    rng = np.random.default_rng(seed)
    return np.repeat(jac(q)[None], m, axis=0), rng.integers(1, 6, m).astype(float), rng.uniform(0.1, 1, m)


POSTURES = [np.array(p, float) for p in ([0, 90, 45], [60, 30, 20], [-30, 120, 100], [100, 45, 10], [20, 10, 130])]
GOALS = [np.array(g) for g in ([1.5, 1.5], [-1.0, 2.0], [2.5, -0.5])]


def cosine(a, b):
    return a @ b / np.linalg.norm(a) / np.linalg.norm(b)


@pytest.mark.parametrize(
    "name, kw, min_cos",
    [("pinv", {}, 0.99), ("oracle", {}, 0.99), ("transpose", {"units": "radian"}, 0.99), ("zero", {}, 0.0)],
)
def test_predicted_hand_change_points_to_goal_and_step_is_1_8_deg(name, kw, min_cos):
    ctl = make_controller(name, **kw)
    for q, g in itertools.product(POSTURES, GOALS):
        J, num, fit = match_set(q)
        u = ctl(J, num, fit, q, fk(q), g)
        assert np.linalg.norm(u) == pytest.approx(1.8)
        assert cosine(jac(q) @ np.radians(u), g - fk(q)) > min_cos


def test_l1_norm_option():
    q = POSTURES[0]
    u = make_controller("pinv", norm="l1", step_deg=1.0)(*match_set(q), q, fk(q), GOALS[0])
    assert np.abs(u).sum() == pytest.approx(1.0)


def test_step_direction_is_error_vector():
    assert np.allclose(step_direction([1.0, 2.0], [0.5, 3.0]), [-0.5, 1.0])


@pytest.mark.parametrize("name", CONTROL_METHODS)
def test_goal_at_hand_gives_zero_command(name):
    q = POSTURES[1]
    assert np.all(make_controller(name)(*match_set(q), q, fk(q), fk(q)) == 0)


# ---- closed loop with the analytic arm ---------------------------------------------------------


def reach_tests(border=0.3):
    """The paper's 78 tests (SPEC section 3), every 7th one: starts from all corners and goals."""
    lo = RANGES[:, 0] + border * np.ptp(RANGES, axis=1)
    hi = RANGES[:, 1] - border * np.ptp(RANGES, axis=1)
    levels = np.stack([lo, (lo + hi) / 2, hi], axis=1)
    cases = []
    for gi in range(3):
        for idx in itertools.product(range(3), repeat=3):
            if idx != (gi,) * 3:
                cases.append((levels[[0, 1, 2], list(idx)], fk(levels[:, gi])))
    assert len(cases) == 78
    return cases[::7]


def closed_loop(ctl, start, goal, max_steps=2000):
    q = start.copy()
    path = [fk(q)]
    ctl.reset()
    while np.linalg.norm(path[-1] - goal) > 0.05 and len(path) <= max_steps:
        u = ctl(jac(q)[None], np.ones(1), np.ones(1), q, path[-1], goal)
        q = np.clip(q + u, RANGES[:, 0], RANGES[:, 1])
        path.append(fk(q))
    return np.array(path)


def efficiencies(ctl):
    return [path_efficiency(closed_loop(ctl, s, g), g, 0.05) for s, g in reach_tests()]


@pytest.mark.parametrize("name, kw", [("pinv", {}), ("pinv", {"null_gain": 0.0}), ("transpose", {"units": "radian"})])
def test_closed_loop_reaches_goals_straight(name, kw):
    effs = efficiencies(make_controller(name, **kw))
    assert all(e is not None for e in effs)
    assert min(effs) > 0.99


def test_transpose_in_degrees_is_less_straight_than_in_radians():
    rad = efficiencies(TransposeInverse(units="radian"))
    deg = efficiencies(TransposeInverse(units="degree"))
    deg_ok = [e for e in deg if e is not None]
    assert np.mean(rad) > 0.99
    assert np.mean(deg_ok) < np.mean(rad) - 0.05


# ---- zero-joint specifics ---------------------------------------------------------------------


def test_zero_joint_cycles_and_reset():
    ctl = ZeroJointInverse()
    q = POSTURES[0]
    args = (*match_set(q), q, fk(q), GOALS[0])
    zeroed = []
    for _ in range(5):
        assert ctl.next_zero_joint == len(zeroed) % 3
        u = ctl(*args)
        zeroed.append(int(np.flatnonzero(u == 0)[0]))
    assert zeroed == [0, 1, 2, 0, 1]
    ctl.reset()
    assert ctl.next_zero_joint == 0


def two_classifiers():
    J1 = np.array([[1.0, 0.5, 0.2], [0.3, 2.0, 0.1]])
    J2 = np.array([[-0.4, 1.2, 0.6], [1.5, 0.2, 0.9]])
    return np.stack([J1, J2]), np.array([1.0, 3.0]), np.array([0.9, 0.1])


def unit(v):
    return v / np.linalg.norm(v) * 1.8


def test_zero_joint_averages_over_micro_classifiers():
    J, num, fit = two_classifiers()
    d = np.array([0.3, -0.2])
    ctl = ZeroJointInverse()
    for zero in range(3):
        free = [j for j in range(3) if j != zero]
        want = np.zeros(3)
        want[free] = (1 * np.linalg.solve(J[0][:, free], d) + 3 * np.linalg.solve(J[1][:, free], d)) / 4
        got = ctl(J, num, fit, np.zeros(3), np.zeros(2), d)
        assert np.allclose(got, unit(np.degrees(want)))


def test_zero_joint_skips_singular_classifiers():
    J, num, fit = two_classifiers()
    J[1][:, 1:] = [[1.0, 2.0], [2.0, 4.0]]  # singular once joint 0 is frozen
    d = np.array([0.3, -0.2])
    got = ZeroJointInverse()(J, num, fit, np.zeros(3), np.zeros(2), d)
    want = np.r_[0.0, np.linalg.solve(J[0][:, 1:], d)]
    assert np.allclose(got, unit(want))
    # all singular -> zero command
    assert np.all(ZeroJointInverse()(J[1:], num[1:], fit[1:], np.zeros(3), np.zeros(2), d) == 0)


def test_zero_joint_straight_wrist_is_singular_for_one_turn():
    # wrist at 0: elbow and wrist columns are parallel, so freezing the shoulder leaves no solution
    q = np.array([100.0, 45.0, 0.0])
    ctl = ZeroJointInverse()
    args = (*match_set(q), q, fk(q), np.array([1.5, 1.5]))
    assert np.all(ctl(*args) == 0)
    assert np.linalg.norm(ctl(*args)) == pytest.approx(1.8)


def test_transpose_averages_per_classifier_iterations_over_micro_classifiers():
    J, num, fit = two_classifiers()
    d = np.array([0.3, -0.2])
    sols = []
    for Ji in J:
        u = np.zeros(3)
        for _ in range(100):
            u += 0.05 * Ji.T @ (d - Ji @ u)
        sols.append(u)
    want = (1 * sols[0] + 3 * sols[1]) / 4
    got = TransposeInverse()(J, num, fit, np.zeros(3), np.zeros(2), d)
    assert np.allclose(got, unit(want))


def random_jacobians(m, seed):
    """M per-radian Jacobians of the arm's size: well-conditioned, near-singular (rows parallel up to
    1e-7 .. 1e-12) and exactly singular (rank 1, one zero row, all zero)."""
    rng = np.random.default_rng(seed)
    J = rng.normal(scale=1.5, size=(m, 2, 3))
    k = m // 6
    row = rng.normal(size=(k, 1, 3))
    J[k:2 * k] = row * np.array([1.0, -0.75])[None, :, None] + 10.0 ** rng.uniform(-12, -7, (k, 1, 1)) \
        * rng.normal(size=(k, 2, 3))                      # near-singular
    J[2 * k:3 * k] = row * np.array([1.0, 2.0])[None, :, None]  # rank 1, exactly (factor 2)
    J[3 * k, 1] = 0.0                                       # one zero row
    J[3 * k + 1] = 0.0                                      # no map at all
    return J


def assert_rows_close(got, want, rtol):
    err = np.linalg.norm(got - want, axis=-1)
    size = np.linalg.norm(want, axis=-1)
    assert np.all(err <= rtol * size), np.max(err / np.where(size > 0, size, 1))


@pytest.mark.parametrize("units", ["radian", "degree"])
@pytest.mark.parametrize("iterations", [1, 2, 3, 64, 100, 101, 255])
@pytest.mark.parametrize("seed", range(3))
def test_transpose_closed_form_equals_literal_iteration(units, iterations, seed):
    J = random_jacobians(60, seed)
    W = J if units == "radian" else J * (np.pi / 180.0)
    d = np.random.default_rng(100 + seed).normal(size=2)
    got = TransposeInverse.iterate(W, d, 0.05, iterations)
    want = TransposeInverse.iterate_reference(W, d, 0.05, iterations)
    assert got.shape == want.shape == (60, 3)
    assert_rows_close(got, want, 1e-9)
    assert np.all(got[31] == 0) and np.all(want[31] == 0)  # zero map: zero command, no NaN
    # the whole controller: numerosity-weighted mean of the literal iterates, in degrees or not
    num = np.random.default_rng(seed).integers(1, 20, 60).astype(float)
    ctl = TransposeInverse(iterations=iterations, units=units)
    raw = ctl.raw_command(J, num, np.ones(60), np.zeros(3), np.zeros(2), d)
    mean = (num / num.sum()) @ want
    assert_rows_close(raw, np.degrees(mean) if units == "radian" else mean, 1e-9)


def test_transpose_closed_form_exactly_singular_match_sets():
    d = np.array([0.3, -0.2])
    rank1 = np.array([[1.0, 2.0]]).T * np.array([[0.5, -1.5, 0.25]])  # row 2 = 2 x row 1, exactly
    for J in (rank1[None], np.zeros((1, 2, 3)), np.array([[[1.0, 0.5, 0.2], [0.0, 0.0, 0.0]]])):
        for rate in (0.05, 0.01):
            assert_rows_close(TransposeInverse.iterate(J, d, rate, 100),
                              TransposeInverse.iterate_reference(J, d, rate, 100), 1e-9)
    assert np.all(TransposeInverse()(np.zeros((2, 2, 3)), np.ones(2), np.ones(2), np.zeros(3), np.zeros(2), d) == 0)


def test_transpose_closed_form_on_the_arm_jacobian():
    for q, g in itertools.product(POSTURES, GOALS):
        J, num, fit = match_set(q)
        d = g - fk(q)
        for W in (J, J * np.pi / 180):  # radians, degrees
            assert_rows_close(TransposeInverse.iterate(W, d, 0.05, 100),
                              TransposeInverse.iterate_reference(W, d, 0.05, 100), 1e-9)


def test_pinv_uses_fitness_weighted_mean_jacobian():
    J, num, fit = two_classifiers()
    d = np.array([0.3, -0.2])
    Jm = (0.9 * J[0] + 0.1 * J[1]) / 1.0
    want = Jm.T @ np.linalg.solve(Jm @ Jm.T + 0.05**2 * np.eye(2), d)
    got = PseudoInverse(null_gain=0, joint_ranges_deg=RANGES)(J, num, fit, np.zeros(3), np.zeros(2), d)
    assert np.allclose(got, unit(want))


# ---- null space -------------------------------------------------------------------------------


def limit_proximity(q):
    return np.max(np.abs((q - RANGES.mean(axis=1)) / (np.ptp(RANGES, axis=1) / 2)))


@pytest.mark.parametrize("q", [[30.0, 145.0, 70.0], [30.0, 5.0, 70.0], [30.0, 60.0, -5.0]])
def test_null_space_moves_away_from_limit_without_changing_hand_motion(q):
    q = np.array(q)
    with_ns, without = PseudoInverse(null_gain=2.0, joint_ranges_deg=RANGES), PseudoInverse(null_gain=0.0,
                                                                                            joint_ranges_deg=RANGES)
    for goal in (fk(q) + [0.3, 0.3], fk(q) + [-0.3, 0.2], fk(q) + [0.1, -0.4]):
        args = (jac(q)[None], np.ones(1), np.ones(1), q, fk(q), goal)
        diff = np.radians(with_ns.raw_command(*args) - without.raw_command(*args))
        assert np.linalg.norm(diff) > 1e-3  # the term does something ...
        assert np.allclose(jac(q) @ diff, 0, atol=1e-10)  # ... in the null space only
        assert limit_proximity(q + with_ns(*args)) < limit_proximity(q + without(*args))


def test_oracle_is_pseudo_inverse():
    assert issubclass(OracleInverse, PseudoInverse)
    assert OracleInverse(joint_ranges_deg=RANGES).damping < PseudoInverse(joint_ranges_deg=RANGES).damping


# ---- bad input --------------------------------------------------------------------------------

Q = np.array([10.0, 60.0, 30.0])
GOOD = dict(jacobians=match_set(Q)[0], numerosity=np.ones(4), fitness=np.ones(4), posture_deg=Q,
            hand=fk(Q), goal=np.array([1.0, 1.0]))


@pytest.mark.parametrize(
    "field, value, word",
    [
        ("jacobians", np.zeros((4, 3, 2)), "jacobians"),
        ("jacobians", np.full((4, 2, 3), np.nan), "NaN"),
        ("numerosity", np.ones(3), "numerosity"),
        ("numerosity", -np.ones(4), "numerosity"),
        ("fitness", np.ones((4, 1)), "fitness"),
        ("posture_deg", np.zeros(2), "posture_deg"),
        ("hand", np.array([np.nan, 0.0]), "hand"),
        ("goal", np.zeros(3), "goal"),
    ],
)
@pytest.mark.parametrize("name", CONTROL_METHODS)
def test_bad_input_raises(name, field, value, word):
    with pytest.raises(ValueError, match=word):
        make_controller(name)(**{**GOOD, field: value})


@pytest.mark.parametrize("name", CONTROL_METHODS)
def test_empty_match_set_raises_no_local_model(name):
    with pytest.raises(NoLocalModel, match="no classifier"):
        make_controller(name)(**{**GOOD, "jacobians": np.zeros((0, 2, 3)), "numerosity": np.zeros(0),
                                  "fitness": np.zeros(0)})


def test_make_controller_unknown_and_bad_parameters():
    with pytest.raises(ValueError, match=r"'newton'.*zero, transpose, pinv, oracle"):
        make_controller("newton")
    with pytest.raises(ValueError, match="units"):
        make_controller("transpose", units="gradian")
    with pytest.raises(ValueError, match="norm"):
        make_controller("zero", norm="linf")
    with pytest.raises(ValueError, match="joint_ranges_deg"):
        make_controller("pinv", joint_ranges_deg=np.zeros((3, 2)))


# ---- compiled kernels against plain numpy / LAPACK statements of the same methods ---------------


def mixed_match_set(m, seed):
    rng = np.random.default_rng(seed)
    J = random_jacobians(m, seed)
    return J, rng.integers(1, 20, m).astype(float), rng.uniform(0, 1, m), rng.normal(size=2)


@pytest.mark.parametrize("seed", range(5))
def test_zero_joint_kernel_equals_per_classifier_linalg_solve(seed):
    J, num, fit, d = mixed_match_set(60, seed)
    ctl = ZeroJointInverse()
    for zero in range(3):
        got = ctl.raw_command(J, num, fit, np.zeros(3), np.zeros(2), d)
        # the near-singular classifiers that pass the 1e-9 test have condition numbers up to ~1e9,
        # so Cramer's rule and LU differ by up to cond * eps
        assert_rows_close(np.radians(got), reference_zero(J, num, d, zero), 1e-6)
        well = slice(32, 60)  # well-conditioned only (random_jacobians): agreement to rounding
        fresh = ZeroJointInverse()
        fresh.turn = zero
        assert_rows_close(np.radians(fresh.raw_command(J[well], num[well], fit[well], np.zeros(3), np.zeros(2), d)),
                          reference_zero(J[well], num[well], d, zero), 1e-12)
    # only singular classifiers: zero command, no NaN
    assert np.all(ZeroJointInverse().raw_command(J[31:32], num[:1], fit[:1], np.zeros(3), np.zeros(2), d) == 0)


@pytest.mark.parametrize("damping, null_gain", [(0.05, 2.0), (0.05, 0.0), (0.0, 2.0), (0.01, 0.5)])
@pytest.mark.parametrize("seed", range(5))
def test_pinv_kernel_equals_linalg_solve_and_pinv(seed, damping, null_gain):
    J, num, fit, d = mixed_match_set(60, seed)
    rng = np.random.default_rng(seed)
    ctl = PseudoInverse(damping=damping, null_gain=null_gain, joint_ranges_deg=RANGES)
    for q in [rng.uniform(RANGES[:, 0], RANGES[:, 1]) for _ in range(5)]:
        got = np.radians(ctl.raw_command(J, num, fit, q, np.zeros(2), d))
        assert_rows_close(got, reference_pinv(J, fit, q, d, damping, null_gain), 1e-8)
        # single classifiers, including near-singular, rank-1, one zero row and the zero map
        for i in (0, 12, 25, 30, 31):
            got = np.radians(ctl.raw_command(J[i:i + 1], num[:1], fit[:1], q, np.zeros(2), d))
            want = reference_pinv(J[i:i + 1], fit[:1], q, d, damping, null_gain)
            if (damping == 0 or null_gain > 0) and 10 <= i < 20:
                # near-singular (sigma_2 / sigma_1 ~ 1e-11): the undamped inverse and the null
                # space's direction are determined only to eps / 1e-11 ~ 1e-5 on either side
                continue
            assert_rows_close(got, want, 1e-7)


def test_pinv_kernel_null_space_projection_of_rank_one_and_zero_maps():
    from control import _kernels

    z = np.array([0.3, -0.7, 0.2])
    for Jm in (np.array([[1.0, 2.0, -0.5], [2.0, 4.0, -1.0]]), np.array([[0.0, 0.0, 0.0], [0.5, 1.0, 1.5]]),
               np.zeros((2, 3)), np.array([[1.0, 0.5, 0.2], [0.3, 2.0, 0.1]])):
        want = (np.eye(3) - np.linalg.pinv(Jm) @ Jm) @ z
        assert np.allclose(_kernels.null_projection(Jm, z), want, atol=1e-14)
        assert np.allclose(_kernels.pinv_solve(Jm, z[:2]), np.linalg.pinv(Jm) @ z[:2], atol=1e-14)


# ---- many episodes at once ----------------------------------------------------------------------


COMFORT = {"secondary": "posture", "posture_goal_deg": [45.0, 90.0, 60.0]}
BATCH_CASES = [(name, {}) for name in CONTROL_METHODS] + [(name, {"locked_joints": (1,
                                                                                    )}) for name in CONTROL_METHODS] + [
    (name, kw) for name in ("pinv", "oracle")
    for kw in (COMFORT, {"secondary": "none"}, {**COMFORT, "locked_joints": (0,)}, {"locked_joints": (0, 2)})]


@pytest.mark.parametrize("name, kw", BATCH_CASES)
def test_batched_commands_equal_one_call_per_episode_bit_for_bit(name, kw):
    """Also with a secondary goal and with locked joints (exactly 0 in every episode's command)."""
    rng = np.random.default_rng(3)
    sizes = [5, 0, 1, 12, 3]  # an empty match set among them
    J = np.concatenate([random_jacobians(60, s)[32:32 + m] for s, m in enumerate(sizes)])
    num = rng.integers(1, 9, len(J)).astype(float)
    fit = rng.uniform(0, 1, len(J))
    fit[:5] = 0.0  # episode 0: pinv falls back to numerosity weights
    offsets = np.r_[0, np.cumsum(sizes)]
    P = rng.uniform(RANGES[:, 0], RANGES[:, 1], (5, 3))
    H, G = rng.normal(size=(5, 2)), rng.normal(size=(5, 2))
    batch, single = make_controller(name, **kw), make_controller(name, **kw)
    for _ in range(4):  # the zero-joint method's turn advances once per batch
        u, has_model = batch.commands(J, num, fit, offsets, P, H, G)
        assert has_model.tolist() == [True, False, True, True, True]
        assert np.all(u[1] == 0)
        assert np.all(u[:, list(kw.get("locked_joints", ()))] == 0.0)
        for a in (0, 2, 3, 4):
            one = make_controller(name, **kw)
            if name == "zero":
                one.turn = single.turn
            sl = slice(offsets[a], offsets[a + 1])
            assert np.array_equal(u[a], one(J[sl], num[sl], fit[sl], P[a], H[a], G[a]))
        single.turn = getattr(single, "turn", 0) + 1


def test_batched_commands_refuse_bad_input_and_custom_controllers():
    from tests.control.reference_control import ReferencePinv

    J, num, fit = match_set(Q)
    args = dict(jacobians=J, numerosity=num, fitness=fit, offsets=[0, 4], postures_deg=Q[None], hands=fk(Q)[None],
                goals=np.array([[1.0, 1.0]]))
    ctl = make_controller("pinv")
    ctl.commands(**args)
    for field, value, word in [("offsets", [0, 3], "offsets"), ("offsets", [1, 4], "offsets"),
                               ("jacobians", J[:, :, :2], "jacobians"), ("numerosity", -num, "non-negative"),
                               ("fitness", np.full(4, np.nan), "fitness"), ("goals", np.zeros((2, 2)), "goals"),
                               ("numerosity", np.zeros(4), "positive sum")]:
        with pytest.raises(ValueError, match=word):
            ctl.commands(**{**args, field: value})
    assert not ReferencePinv(joint_ranges_deg=RANGES).batched
    with pytest.raises(NotImplementedError, match="ReferencePinv"):
        ReferencePinv(joint_ranges_deg=RANGES).commands(**args)


def test_limit_gradient_points_away_from_the_nearer_limit():
    """z = -s^3 with s the position in the range (centre 0, limits +-1): toward the centre from
    either side, zero at the centre (scripts/mutate.py M15 survived without this test)."""
    ctl = PseudoInverse(joint_ranges_deg=RANGES)
    centre = RANGES.mean(axis=1)
    np.testing.assert_array_equal(ctl.limit_gradient(centre), np.zeros(3))
    high = RANGES[:, 1] - 0.1 * np.ptp(RANGES, axis=1)
    low = RANGES[:, 0] + 0.1 * np.ptp(RANGES, axis=1)
    assert np.all(ctl.limit_gradient(high) < 0) and np.all(ctl.limit_gradient(low) > 0)
    np.testing.assert_allclose(ctl.limit_gradient(high), -(0.8 ** 3) * np.ones(3))


# ---- the approach near a goal -------------------------------------------------------------------


@pytest.mark.parametrize("name", CONTROL_METHODS)
def test_approach_takes_a_fraction_of_the_way_near_the_goal_and_full_steps_far_from_it(name):
    """approach=a: a * the raw command where that is under a full step (so pinv on an exact map moves
    the predicted hand a of the way to the goal), a full step of 1.8 degrees otherwise; batched the
    same as one call per episode, bit for bit."""
    q = POSTURES[1]
    J, num, fit = match_set(q, m=1)
    near, far = fk(q) + np.array([0.005, -0.01]), GOALS[0]
    sizes = []
    for goal in (near, far):  # fresh controllers each time: the zero-joint method's turn advances per call
        raw = make_controller(name).raw_command(J, num, fit, q, fk(q), goal)
        u = make_controller(name, approach=0.25)(J, num, fit, q, fk(q), goal)
        sizes.append(0.25 * np.linalg.norm(raw))
        if sizes[-1] < 1.8:
            np.testing.assert_allclose(u, 0.25 * raw, rtol=1e-12)
            if name in ("pinv", "oracle"):  # an exact map: a quarter of the way, to first order (damped)
                np.testing.assert_allclose(jac(q) @ np.radians(u), 0.25 * (goal - fk(q)), rtol=1e-2)
        else:
            assert np.array_equal(u, make_controller(name)(J, num, fit, q, fk(q), goal))
    assert sizes[0] < 1.8 < sizes[1]  # both cases were met
    batch = make_controller(name, approach=0.25)
    u, _ = batch.commands(np.concatenate([J, J]), np.r_[num, num], np.r_[fit, fit], np.array([0, 1, 2]),
                          np.array([q, q]), np.array([fk(q), fk(q)]), np.array([near, far]))
    for a, goal in enumerate((near, far)):
        one = make_controller(name, approach=0.25)
        if name == "zero":
            one.turn = a and 0  # one batch advances the turn once: both episodes hold joint 0
        assert np.array_equal(u[a], one(J, num, fit, q, fk(q), goal))


def test_approach_must_be_a_fraction():
    for bad in (0, -0.1, 1.5, float("nan"), "0.5"):
        with pytest.raises(ValueError, match="approach must be None or a number in"):
            make_controller("pinv", approach=bad)
