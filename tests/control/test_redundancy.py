"""Redundancy resolved during movement (Stalph & Butz, GPEM 2012): the null-space goal
(``secondary=``) of the pseudo-inverse and the locked joints (``locked_joints=``) of every
controller, on synthetic chains with analytic kinematics written here (no MuJoCo): planar chains
of 3 and 5 links and a 3-D chain (a base yaw and four pitch joints)."""

import numpy as np
import pytest

from control import OracleInverse, PseudoInverse, ZeroJointInverse
from tests.control._arms import PAPER_RANGES, make_controller
from tests.control.reference_control import reference_pinv


class PlanarChain:
    """Links of ``lengths`` in the plane, joint k turning everything beyond it (angles in degrees)."""

    def __init__(self, lengths, ranges):
        self.lengths = np.asarray(lengths, float)
        self.ranges = np.asarray(ranges, float)
        self.n, self.d = len(self.lengths), 2

    def fk(self, q_deg):
        a = np.cumsum(np.radians(q_deg))
        return np.array([self.lengths @ np.cos(a), self.lengths @ np.sin(a)])

    def jac(self, q_deg):
        """Hand units per radian: column k sums the links from joint k outward."""
        a = np.cumsum(np.radians(q_deg))
        xs, ys = self.lengths * np.cos(a), self.lengths * np.sin(a)
        return np.array([-np.cumsum(ys[::-1])[::-1], np.cumsum(xs[::-1])[::-1]])


class SpatialChain:
    """A base yaw about z, then a planar pitch chain in the vertical plane the yaw turns."""

    def __init__(self, lengths, ranges):
        self.plane = PlanarChain(lengths, ranges[1:])
        self.ranges = np.asarray(ranges, float)
        self.n, self.d = 1 + len(lengths), 3

    def fk(self, q_deg):
        r, z = self.plane.fk(q_deg[1:])
        yaw = np.radians(q_deg[0])
        return np.array([r * np.cos(yaw), r * np.sin(yaw), z])

    def jac(self, q_deg):
        (r, _), (dr, dz) = self.plane.fk(q_deg[1:]), self.plane.jac(q_deg[1:])
        c, s = np.cos(np.radians(q_deg[0])), np.sin(np.radians(q_deg[0]))
        yaw = np.array([-r * s, r * c, 0.0])
        return np.column_stack([yaw, np.stack([dr * c, dr * s, dz])])


THREE = PlanarChain([1.4, 1.4, 0.8], [[-60.0, 150.0], [0.0, 150.0], [-10.0, 150.0]])  # the paper's arm
FIVE = PlanarChain([0.9, 0.75, 0.6, 0.45, 0.3], [[-90, 90], [-30, 150], [-120, 60], [0, 140], [-100, 100]])
SPATIAL = SpatialChain([1.0, 0.8, 0.5, 0.3], [[-170, 170], [-20, 120], [-130, 10], [-90, 90], [-60, 110]])
CHAINS = {"three": THREE, "five": FIVE, "spatial": SPATIAL}
COMFORT = {"three": np.array([45.0, 90.0, 60.0]), "five": np.array([10.0, 60.0, -40.0, 70.0, 0.0]),
           "spatial": np.array([0.0, 50.0, -60.0, 0.0, 30.0])}


def inside(chain, rng, size=None, border=0.0):
    lo, hi = chain.ranges[:, 0], chain.ranges[:, 1]
    pad = border * (hi - lo)
    return rng.uniform(lo + pad, hi - pad, size=None if size is None else (size, chain.n))


@pytest.mark.parametrize("chain", CHAINS.values(), ids=CHAINS)
def test_jacobians_match_finite_differences(chain):
    q = inside(chain, np.random.default_rng(0))
    h = 1e-6
    num = np.stack([(chain.fk(q + np.degrees(h) * e) - chain.fk(q - np.degrees(h) * e)) / (2 * h)
                    for e in np.eye(chain.n)], 1)
    np.testing.assert_allclose(chain.jac(q), num, atol=1e-7)


def noisy_match_set(chain, q, rng, m=4):
    """m classifiers near the true map (a learned model's spread), numerosities and fitnesses."""
    J = chain.jac(q)[None] + rng.normal(scale=0.05, size=(m, chain.d, chain.n))
    return J, rng.integers(1, 6, m).astype(float), rng.uniform(0.1, 1.0, m)


def pinv_controller(name, secondary="limits", **kw):
    chain = CHAINS[name]
    extra = {"posture_goal_deg": COMFORT[name]} if secondary == "posture" else {}
    return PseudoInverse(joint_ranges_deg=chain.ranges, secondary=secondary, **extra, **kw)


# ---- the null-space goal ----------------------------------------------------------------------------


@pytest.mark.parametrize("name", CHAINS)
@pytest.mark.parametrize("secondary", ["limits", "posture"])
def test_the_null_space_term_leaves_the_predicted_hand_change_alone(name, secondary):
    """J u with the secondary goal equals J u without it, for the map the controller inverts (the
    fitness-weighted mean of the match set); and the term does move the joints."""
    chain, rng = CHAINS[name], np.random.default_rng(7)
    without = pinv_controller(name, "none")
    with_term = pinv_controller(name, secondary)
    moved = []
    for _ in range(40):
        q = inside(chain, rng, border=0.02)
        J, num, fit = noisy_match_set(chain, q, rng)
        goal = chain.fk(inside(chain, rng))
        args = (J, num, fit, q, chain.fk(q), goal)
        u0, u1 = np.radians(without.raw_command(*args)), np.radians(with_term.raw_command(*args))
        Jm = np.tensordot(fit / fit.sum(), J, axes=(0, 0))
        np.testing.assert_allclose(Jm @ u1, Jm @ u0, rtol=0, atol=1e-12 * np.linalg.norm(u1) * np.abs(Jm).max())
        moved.append(np.linalg.norm(u1 - u0) / np.linalg.norm(u0))
    assert np.median(moved) > 0.2  # measured: 0.4 .. 1.8


@pytest.mark.parametrize("name", CHAINS)
def test_the_posture_term_turns_toward_the_comfort_posture(name):
    """The null-space part of the command has a positive component along z = -(q - q*) / half range
    (z^T N z >= 0), written out here, not taken from the controller."""
    chain, rng = CHAINS[name], np.random.default_rng(8)
    ctl, without = pinv_controller(name, "posture"), pinv_controller(name, "none")
    half = np.ptp(chain.ranges, axis=1) / 2
    for _ in range(30):
        q = inside(chain, rng)
        args = (chain.jac(q)[None], np.ones(1), np.ones(1), q, chain.fk(q), chain.fk(inside(chain, rng)))
        z = -(q - COMFORT[name]) / half
        np.testing.assert_allclose(ctl.secondary_gradient(q), z, rtol=1e-15)
        assert (ctl.raw_command(*args) - without.raw_command(*args)) @ z > 0


@pytest.mark.parametrize("name", CHAINS)
@pytest.mark.parametrize("damping, gain", [(0.05, 2.0), (0.0, 2.0), (0.01, 0.5)])
def test_posture_kernels_equal_the_numpy_statement(name, damping, gain):
    """The 2x3 closed forms (three links) and the ``_nd`` kernels against ``reference_pinv``."""
    chain, rng = CHAINS[name], np.random.default_rng(9)
    ctl = pinv_controller(name, "posture", damping=damping, null_gain=gain)
    for _ in range(20):
        q = inside(chain, rng)
        J, num, fit = noisy_match_set(chain, q, rng)
        hand, goal = chain.fk(q), chain.fk(inside(chain, rng))
        want = reference_pinv(J, fit, q, goal - hand, damping, gain, chain.ranges, "posture", COMFORT[name])
        np.testing.assert_allclose(np.radians(ctl.raw_command(J, num, fit, q, hand, goal)), want, rtol=1e-9,
                                   atol=1e-12)


@pytest.mark.parametrize("name", CHAINS)
def test_no_secondary_is_a_zero_null_gain_bit_for_bit(name):
    chain, rng = CHAINS[name], np.random.default_rng(10)
    none, zero_gain = pinv_controller(name, "none"), pinv_controller(name, null_gain=0.0)
    for _ in range(20):
        q = inside(chain, rng)
        args = (*noisy_match_set(chain, q, rng), q, chain.fk(q), chain.fk(inside(chain, rng)))
        np.testing.assert_array_equal(none(*args), zero_gain(*args))


def test_posture_commands_are_positively_homogeneous_in_the_wanted_change():
    """The null-space term is scaled by |J+ d|, so the raw command scales with d (and after the
    rescale to 1.8 degrees only d's direction counts)."""
    rng = np.random.default_rng(11)
    for name in CHAINS:
        chain, ctl = CHAINS[name], pinv_controller(name, "posture")
        q = inside(chain, rng)
        J, num, fit = noisy_match_set(chain, q, rng)
        d = rng.normal(size=chain.d)
        raw = ctl.raw_command(J, num, fit, q, np.zeros(chain.d), d)
        np.testing.assert_allclose(ctl.raw_command(J, num, fit, q, np.zeros(chain.d), 3.5 * d), 3.5 * raw, rtol=1e-12)
        np.testing.assert_allclose(ctl(J, num, fit, q, np.zeros(chain.d), 0.01 * d), ctl(J, num, fit, q,
                                                                                         np.zeros(chain.d), d),
                                   rtol=1e-12)


# ---- closed loop on the five-link chain with the true Jacobian ------------------------------------------


def closed_loop(chain, ctl, start, goal, max_steps=1500, radius=0.02):
    """(reached, final posture, postures visited) of one reach with the true Jacobian, the plant
    clipping to the ranges."""
    q, visited = start.copy(), [start.copy()]
    ctl.reset()
    for _ in range(max_steps):
        hand = chain.fk(q)
        if np.linalg.norm(hand - goal) <= radius:
            return True, q, np.array(visited)
        q = np.clip(q + ctl(chain.jac(q)[None], np.ones(1), np.ones(1), q, hand, goal), *chain.ranges.T)
        visited.append(q)
    return bool(np.linalg.norm(chain.fk(q) - goal) <= radius), q, np.array(visited)


def comfort_runs(secondary, n_tests=50, seed=1, **kw):
    """(successes, mean normalised distance of the final posture from the comfort posture) over
    n_tests random starts and random goals (hands of random postures), 10 % off the limits."""
    chain, comfort = FIVE, COMFORT["five"]
    rng = np.random.default_rng(seed)
    starts = inside(chain, rng, n_tests, 0.1)
    goals = [chain.fk(p) for p in inside(chain, rng, n_tests, 0.1)]
    extra = {"posture_goal_deg": comfort} if secondary == "posture" else {}
    ctl = OracleInverse(joint_ranges_deg=chain.ranges, secondary=secondary, **extra, **kw)
    runs = [closed_loop(chain, ctl, s, g) for s, g in zip(starts, goals)]
    half = np.ptp(chain.ranges, axis=1) / 2
    return sum(r[0] for r in runs), float(np.mean([np.linalg.norm((r[1] - comfort) / half) for r in runs]))


def test_with_the_posture_goal_reaches_end_closer_to_the_comfort_posture():
    """50 reaches on the five-link chain: the final postures end nearer the comfort posture with
    secondary='posture' than with none (and than with the limit goal), without losing a reach
    (measured: none 46/50 at distance 1.045, limits 49/50 at 0.817, posture 47/50 at 0.685)."""
    ok_none, dist_none = comfort_runs("none")
    ok_limits, dist_limits = comfort_runs("limits")
    ok_posture, dist_posture = comfort_runs("posture")
    assert ok_posture >= ok_none >= 40
    assert dist_posture < 0.8 * dist_none and dist_posture < dist_limits


# ---- locked joints ---------------------------------------------------------------------------------

#: (method, keyword arguments) with the joints they lock on each chain: the zero-joint method needs
#: d or d + 1 free joints (turning over them), so it locks enough joints to get there
LOCKS = {
    "three": [("pinv", (1,)), ("oracle", (2,)), ("transpose", (0,)), ("zero", (1,)), ("pinv", (0, 2))],
    "five": [("pinv", (2,)), ("oracle", (0, 4)), ("transpose", (3,)), ("zero", (1, 3)), ("zero", (0, 2, 4))],
    "spatial": [("pinv", (2,)), ("oracle", (4,)), ("transpose", (1,)), ("zero", (3,)), ("zero", (1, 4))],
}
LOCK_CASES = [(name, method, locked) for name, cases in LOCKS.items() for method, locked in cases]


def lock_controller(name, method, locked, **kw):
    chain = CHAINS[name]
    if method in ("pinv", "oracle"):
        kw["joint_ranges_deg"] = chain.ranges
    return make_controller(method, locked_joints=locked, **kw)


def free_of(chain, locked):
    return np.array([j for j in range(chain.n) if j not in locked])


@pytest.mark.parametrize("name, method, locked", LOCK_CASES)
def test_a_locked_joint_is_never_moved_and_the_rest_solve_as_if_it_were_not_there(name, method, locked):
    """The command on the arm with locked joints is the command of the same controller on the arm
    without their columns (and without their ranges and comfort angles), with exact zeros put in."""
    chain, rng = CHAINS[name], np.random.default_rng(12)
    free = free_of(chain, locked)
    for secondary in (["limits", "posture"] if method in ("pinv", "oracle") else [None]):
        kw = {} if secondary is None else {"secondary": secondary}
        if secondary == "posture":
            kw["posture_goal_deg"] = COMFORT[name]
        ctl = lock_controller(name, method, locked, **kw)
        if secondary is not None:
            kw.update(joint_ranges_deg=chain.ranges[free], posture_goal_deg=kw.get("posture_goal_deg", [None])[free]
                      if secondary == "posture" else None)
            kw = {k: v for k, v in kw.items() if v is not None}
        small = make_controller(method, **kw)
        for _ in range(12):
            q = inside(chain, rng)
            J, num, fit = noisy_match_set(chain, q, rng)
            hand, goal = chain.fk(q), chain.fk(inside(chain, rng))
            u = ctl(J, num, fit, q, hand, goal)
            assert np.all(u[list(locked)] == 0.0) and np.linalg.norm(u) == pytest.approx(1.8)
            want = small(np.ascontiguousarray(J[:, :, free]), num, fit, q[free], hand, goal)
            np.testing.assert_array_equal(u[free], want)


@pytest.mark.parametrize("name, method, locked", LOCK_CASES)
def test_closed_loop_keeps_a_locked_joint_still_and_reaches_what_the_others_can(name, method, locked):
    """Reaches toward goals the free joints can reach (the hand of a posture that differs from the
    start by up to 40 degrees in free joints only, 10 % off their limits): every one is reached
    (within 0.05, the paper's radius), and the locked joints never move a bit."""
    chain, rng = CHAINS[name], np.random.default_rng(13)
    free, locked = free_of(chain, locked), list(locked)
    ctl = lock_controller(name, method, locked)
    pad = 0.1 * np.ptp(chain.ranges, axis=1)
    steps = []
    for _ in range(10):
        start = inside(chain, rng, border=0.15)
        target = start.copy()
        lo, hi = chain.ranges[:, 0] + pad, chain.ranges[:, 1] - pad
        target[free] = np.clip(start + rng.uniform(-40, 40, chain.n), lo, hi)[free]
        ok, q, visited = closed_loop(chain, ctl, start, chain.fk(target), max_steps=1000, radius=0.05)
        assert np.all(visited[:, locked] == start[locked])
        assert ok
        steps.append(len(visited))
    assert max(steps) > 10  # real reaches, not goals at the start


def test_the_step_has_its_norm_over_all_joints_with_l1_too():
    chain, rng = FIVE, np.random.default_rng(14)
    q = inside(chain, rng)
    J, num, fit = noisy_match_set(chain, q, rng)
    u = make_controller("pinv", joint_ranges_deg=chain.ranges, norm="l1", step_deg=2.0,
                        locked_joints=(1, 2))(J, num, fit, q, chain.fk(q), chain.fk(inside(chain, rng)))
    assert u[1] == u[2] == 0.0 and np.abs(u).sum() == pytest.approx(2.0)


def test_the_null_space_term_does_not_move_a_locked_joint():
    """Even with the arm against the locked joint's limit (where its z is largest), raw commands
    keep it at exactly 0, with either goal."""
    chain, rng = FIVE, np.random.default_rng(15)
    q = inside(chain, rng)
    q[2] = chain.ranges[2, 1] - 0.5
    J, num, fit = noisy_match_set(chain, q, rng)
    for secondary in ("limits", "posture"):
        ctl = pinv_controller("five", secondary, locked_joints=(2,))
        assert abs(ctl.secondary_gradient(q)[2]) > 0.5
        assert ctl.raw_command(J, num, fit, q, chain.fk(q), chain.fk(q) + [0.1, 0.1])[2] == 0.0


def test_zero_joint_turns_over_the_free_joints_only():
    chain, rng = FIVE, np.random.default_rng(16)
    ctl = ZeroJointInverse(locked_joints=(1, 3))
    q = inside(chain, rng)
    args = (*noisy_match_set(chain, q, rng), q, chain.fk(q), chain.fk(q) + [0.2, -0.1])
    still = [tuple(np.flatnonzero(ctl(*args) == 0)) for _ in range(4)]
    assert still == [(0, 1, 3), (1, 2, 3), (1, 3, 4), (0, 1, 3)]
    square = ZeroJointInverse(locked_joints=(0, 1, 3))  # two free joints in the plane: solved directly
    assert [tuple(np.flatnonzero(square(*args) == 0)) for _ in range(2)] == [(0, 1, 3)] * 2


# ---- bad input ------------------------------------------------------------------------------------


@pytest.mark.parametrize("name", ["pinv", "oracle"])
@pytest.mark.parametrize("kw, pattern", [
    ({"secondary": "comfort"}, r"secondary must be one of 'limits', 'posture', 'none', got 'comfort'"),
    ({"secondary": None}, r"secondary must be one of .*got None"),
    ({"secondary": "posture"}, r"secondary='posture' needs posture_goal_deg"),
    ({"secondary": "posture", "posture_goal_deg": [45.0, 90.0]}, r"posture_goal_deg must have shape \(3,\).*\(2,\)"),
    ({"secondary": "posture", "posture_goal_deg": [[45.0, 90.0, 60.0]]}, r"posture_goal_deg must have shape \(3,\)"),
    ({"secondary": "posture", "posture_goal_deg": [45.0, np.nan, 60.0]}, r"posture_goal_deg contains NaN"),
    ({"secondary": "posture", "posture_goal_deg": [45.0, 90.0, np.inf]}, r"posture_goal_deg contains NaN or inf"),
    ({"secondary": "posture", "posture_goal_deg": [45.0, -5.0, 60.0]},
     r"posture_goal_deg joint 1 is -5 degrees, outside joint_ranges_deg \[0, 150\]"),
    ({"posture_goal_deg": [45.0, 90.0, 60.0]}, r"posture_goal_deg is used only with secondary='posture'"),
    ({"locked_joints": (1, 1)}, r"locked_joints lists joint\(s\) \[1\] more than once"),
    ({"locked_joints": (-1,)}, r"locked_joints must hold joint indices .*-1"),
    ({"locked_joints": (0.5,)}, r"locked_joints must hold joint indices .*0.5"),
    ({"locked_joints": (True,)}, r"locked_joints must hold joint indices .*True"),
    ({"locked_joints": 2}, r"locked_joints must be a tuple of joint indices, got 2"),
])
def test_bad_redundancy_options_are_refused_by_name(name, kw, pattern):
    with pytest.raises(ValueError, match=pattern):
        make_controller(name, **kw)


@pytest.mark.parametrize("name", ["zero", "transpose"])
def test_bad_locked_joints_are_refused_on_every_controller(name):
    with pytest.raises(ValueError, match="more than once"):
        make_controller(name, locked_joints=[0, 2, 0])
    with pytest.raises(ValueError, match="joint indices"):
        make_controller(name, locked_joints=("1",))


@pytest.mark.parametrize("method", ["zero", "transpose", "pinv", "oracle"])
def test_locked_joints_out_of_range_are_refused_when_the_jacobians_show_the_arm(method):
    """The controller learns n from the first Jacobians: an index >= n is refused there, in the
    one-episode call and in the batch, and so is locking every joint."""
    chain, rng = THREE, np.random.default_rng(17)
    q = inside(chain, rng)
    J, num, fit = noisy_match_set(chain, q, rng)
    args = (J, num, fit, q, chain.fk(q), chain.fk(q) + 0.1)
    ctl = make_controller(method, locked_joints=(1, 3))  # fine until it meets a 3-joint arm
    with pytest.raises(ValueError, match=r"locked_joints \[3\] out of range for an arm of 3 joints \(indices 0..2\)"):
        ctl(*args)
    with pytest.raises(ValueError, match=r"locked_joints \[3\] out of range"):
        ctl.commands(J, num, fit, [0, len(J)], q[None], chain.fk(q)[None], chain.fk(q)[None] + 0.1)
    with pytest.raises(ValueError, match=r"lock all 3 joints"):
        make_controller(method, locked_joints=(0, 1, 2))(*args)


def test_zero_joint_with_locks_that_leave_no_square_system_names_the_other_methods():
    chain, rng = FIVE, np.random.default_rng(18)
    q = inside(chain, rng)
    args = (*noisy_match_set(chain, q, rng), q, chain.fk(q), chain.fk(q) + 0.1)
    for locked in ((2,), (0, 1, 2, 3)):
        f = 5 - len(locked)
        with pytest.raises(ValueError,
                           match=fr"n=5 joints, {f} free with locked_joints=.*d=2: use 'transpose' or 'pinv'"):
            ZeroJointInverse(locked_joints=locked)(*args)


def test_secondary_gradient_checks_the_posture():
    with pytest.raises(ValueError, match=r"posture_deg must have shape \(3,\)"):
        PseudoInverse(joint_ranges_deg=PAPER_RANGES).secondary_gradient([1.0, 2.0])
    np.testing.assert_array_equal(PseudoInverse(secondary="none",
                                                joint_ranges_deg=PAPER_RANGES).secondary_gradient([1.0, 2.0,
                                                                                                   3.0]), np.zeros(3))
