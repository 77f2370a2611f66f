"""Each XCSF mechanism against an independent computation: oracle vectors from the C library,
batch least squares, brute-force Mahalanobis distances, hand-built populations."""
import json
import math

import numba
import numpy as np
import pytest

from xcsf.conditions import (
    AXIS_ELLIPSOID,
    ELLIPSOID,
    INTERVAL,
    contains,
    distance2,
    identity,
    largest_singular_value,
    rotation_matrix,
    write_transform,
)
from xcsf.evolution import tournament
from xcsf.population import (
    BLOCK,
    Params,
    allocate,
    block_votes,
    delete_excess,
    first_above,
    lane_sum,
    remove_row,
    roulette_pick,
    votes_length,
)
from xcsf.rls import reset_gain, rls_update


def one_condition(center, stretch, angles, kind):
    k = len(center)
    c = np.asarray(center, float).reshape(1, k)
    s = np.asarray(stretch, float).reshape(1, k)
    a = np.asarray(angles, float)
    t = np.zeros((1, k, k))
    write_transform(t[0], s[0], a, kind)
    return c, s, t


def givens_product(angles, k):
    """R built independently: explicit plane-rotation matrices multiplied in lexicographic order."""
    rot = np.eye(k)
    a = 0
    for i in range(k):
        for j in range(i + 1, k):
            g = np.eye(k)
            g[i, i] = g[j, j] = math.cos(angles[a])
            g[i, j] = -math.sin(angles[a])
            g[j, i] = math.sin(angles[a])
            rot = rot @ g
            a += 1
    return rot


# ---------------------------------------------------------------- RLS

def test_rls_matches_oracle_vectors(oracle_dir):
    d = json.loads((oracle_dir / "oracle_rls_vectors.json").read_text())
    p = len(d["weights_before"])
    weights = np.array(d["weights_before"], float).reshape(1, 1, p)
    gain = np.array(d["matrix_before"], float).reshape(1, p, p)
    phi = np.concatenate([[d["x0"]], d["x"]])
    np.testing.assert_allclose(weights[0, 0] @ phi, d["expected_prediction_before"], atol=1e-9)
    rls_update(weights, gain, 0, phi, np.array(d["y"], float), d["lam"], 1000.0, np.empty(4 * p + p * p))
    np.testing.assert_allclose(weights[0, 0], d["weights_after"], atol=1e-9)
    np.testing.assert_allclose(gain[0].ravel(), d["matrix_after"], rtol=1e-6, atol=5e-7)


def test_rls_equals_batch_least_squares_with_prior():
    """RLS from W0 = 0, P0 = delta I minimises sum (y - W phi)^2 + |W|^2 / delta exactly."""
    rng = np.random.default_rng(1)
    n, d, m, delta = 200, 3, 2, 1000.0
    phis = np.hstack([np.ones((n, 1)), rng.uniform(-1, 1, (n, d))])
    true_w = rng.normal(size=(m, d + 1))
    ys = phis @ true_w.T + 0.05 * rng.normal(size=(n, m))
    weights = np.zeros((1, m, d + 1))
    gain = np.zeros((1, d + 1, d + 1))
    reset_gain(gain[0], delta)
    scratch = np.empty(4 * (d + 1) + (d + 1) ** 2)
    for phi, y in zip(phis, ys):
        rls_update(weights, gain, 0, phi, y, 1.0, delta, scratch)
    a = phis.T @ phis + np.eye(d + 1) / delta
    batch = np.linalg.solve(a, phis.T @ ys).T
    np.testing.assert_allclose(weights[0], batch, rtol=1e-8, atol=1e-8)
    np.testing.assert_allclose(gain[0], np.linalg.inv(a), rtol=1e-6, atol=1e-10)


def test_rls_forgetting_factor_matches_weighted_least_squares():
    rng = np.random.default_rng(2)
    n, lam, delta = 100, 0.95, 1e4
    phis = np.hstack([np.ones((n, 1)), rng.uniform(-1, 1, (n, 2))])
    ys = rng.normal(size=(n, 1))
    weights, gain = np.zeros((1, 1, 3)), np.zeros((1, 3, 3))
    reset_gain(gain[0], delta)
    for phi, y in zip(phis, ys):
        rls_update(weights, gain, 0, phi, y, lam, delta, np.empty(21))
    w = lam ** np.arange(n - 1, -1, -1)
    a = (phis * w[:, None]).T @ phis + lam ** n * np.eye(3) / delta
    batch = np.linalg.solve(a, (phis * w[:, None]).T @ ys).T
    np.testing.assert_allclose(weights[0], batch, rtol=1e-7, atol=1e-9)


@numba.njit
def _many_narrow_updates(weights, gain, n, seed):
    np.random.seed(seed)
    phi = np.empty(4)
    target = np.empty(2)
    scratch = np.empty(32)
    phi[0] = 1.0
    for _ in range(n):
        # a narrow classifier: its inputs barely vary around a point
        phi[1] = 0.5 + 1e-4 * np.random.random()
        phi[2] = -0.3 + 1e-4 * np.random.random()
        phi[3] = 0.2 + 1e-4 * np.random.random()
        target[0] = 2.0 * phi[1] - phi[2]
        target[1] = phi[3]
        rls_update(weights, gain, 0, phi, target, 1.0, 1000.0, scratch)


def test_rls_gain_stays_symmetric_positive_definite_over_a_million_updates():
    weights, gain = np.zeros((1, 2, 4)), np.zeros((1, 4, 4))
    reset_gain(gain[0], 1000.0)
    _many_narrow_updates(weights, gain, 1_000_000, 3)
    g = gain[0]
    assert np.all(np.isfinite(g)) and np.all(np.isfinite(weights))
    np.testing.assert_array_equal(g, g.T)
    assert np.linalg.eigvalsh(g).min() > 0
    phi = np.array([1.0, 0.50005, -0.29995, 0.20005])
    np.testing.assert_allclose(weights[0] @ phi, [2 * 0.50005 + 0.29995, 0.20005], atol=1e-6)


# ---------------------------------------------------------------- conditions

@pytest.mark.parametrize("k", [1, 2, 3, 5, 7])
def test_rotations_are_orthonormal_and_match_explicit_givens_products(k):
    rng = np.random.default_rng(k)
    for _ in range(20):
        angles = rng.uniform(0, 2 * np.pi, k * (k - 1) // 2)
        rot = rotation_matrix(angles, k)
        np.testing.assert_allclose(rot @ rot.T, np.eye(k), atol=1e-12)
        assert np.linalg.det(rot) == pytest.approx(1.0)
        np.testing.assert_allclose(rot, givens_product(angles, k), atol=1e-12)


@pytest.mark.parametrize("k", [2, 3, 5])
def test_ellipsoid_distance_matches_brute_force_mahalanobis(k):
    rng = np.random.default_rng(10 + k)
    for _ in range(200):
        center = rng.random(k)
        stretch = rng.uniform(0.05, 1.0, k)
        angles = rng.uniform(0, 2 * np.pi, k * (k - 1) // 2)
        x = rng.random(k)
        rot = givens_product(angles, k)
        cov_inv = rot @ np.diag(1 / stretch ** 2) @ rot.T
        expected = (x - center) @ cov_inv @ (x - center)
        c, s, t = one_condition(center, stretch, angles, ELLIPSOID)
        assert distance2(x, c, s, t, 0, ELLIPSOID, len(x)) == pytest.approx(expected, rel=1e-10)


def test_zero_angle_ellipsoids_match_oracle_vectors(oracle_dir):
    d = json.loads((oracle_dir / "oracle_ellipsoid_vectors.json").read_text())
    for case in d["match_cases"]:
        k = len(case["center"])
        for kind in (ELLIPSOID, AXIS_ELLIPSOID):
            c, s, t = one_condition(case["center"], case["spread"], np.zeros(k * (k - 1) // 2 if
                                    kind == ELLIPSOID else 0), kind)
            d2 = distance2(np.array(case["x"]), c, s, t, 0, kind, len(case["x"]))
            assert d2 == pytest.approx(case["dist"], rel=1e-9)
            assert (d2 < 1) == case["expected_match"]
    g = d["general_case"]
    k = len(g["c1_center"])
    zeros = np.zeros(k * (k - 1) // 2)
    for outer, inner, expected in [("c1", "c2", g["c1_more_general_than_c2"]),
                                   ("c2", "c1", g["c2_more_general_than_c1"])]:
        co, so, to = one_condition(g[f"{outer}_center"], g[f"{outer}_spread"], zeros, ELLIPSOID)
        assert contains(co[0], so[0], to[0], np.array(g[f"{inner}_center"]),
                        np.array(g[f"{inner}_spread"]), zeros, ELLIPSOID) == expected


def test_interval_distance_is_the_largest_scaled_offset():
    c, s, t = one_condition([0.5, 0.5], [0.1, 0.4], [], INTERVAL)
    assert distance2(np.array([0.55, 0.9]), c, s, t, 0, INTERVAL, 2) == pytest.approx(1.0)
    assert distance2(np.array([0.58, 0.6]), c, s, t, 0, INTERVAL, 2) == pytest.approx(0.64)


@pytest.mark.parametrize("k", [2, 3])
def test_containment_is_sound_and_exact_for_copies(k):
    """Whenever ``contains`` says yes, sampled points of the inner ellipsoid lie in the outer one;
    a copy (or a shrunk concentric copy) is always contained."""
    rng = np.random.default_rng(20 + k)
    n_ang = k * (k - 1) // 2
    said_yes = 0
    for _ in range(300):
        co, so = rng.random(k), rng.uniform(0.1, 0.6, k)
        ao = rng.uniform(0, 2 * np.pi, n_ang)
        c_out, s_out, t_out = one_condition(co, so, ao, ELLIPSOID)
        assert contains(co, so, t_out[0], co, so, ao, ELLIPSOID)
        assert contains(co, so, t_out[0], co, 0.9 * so, ao, ELLIPSOID)
        ci = co + rng.normal(0, 0.1, k)
        si = so * rng.uniform(0.1, 1.0, k)
        ai = rng.uniform(0, 2 * np.pi, n_ang)
        if contains(co, so, t_out[0], ci, si, ai, ELLIPSOID):
            said_yes += 1
            u = rng.normal(size=(500, k))
            u /= np.linalg.norm(u, axis=1, keepdims=True)
            points = ci + (u * si) @ givens_product(ai, k).T
            for pt in points:
                assert distance2(pt, c_out, s_out, t_out, 0, ELLIPSOID, len(pt)) <= 1 + 1e-9
    assert said_yes > 5


@pytest.mark.parametrize("k", [2, 3])
def test_containment_refuses_a_copy_that_sticks_out_a_little(k):
    """Exact to round-off, not to a slack: a concentric copy 0.5% larger, or a copy whose centre moved
    0.5% of the way to the boundary, is not contained (a loose tolerance would let such parents
    subsume more general offspring: scripts/mutate.py M05)."""
    rng = np.random.default_rng(40 + k)
    n_ang = k * (k - 1) // 2
    for _ in range(50):
        co, so = rng.random(k), rng.uniform(0.1, 0.6, k)
        ao = rng.uniform(0, 2 * np.pi, n_ang)
        _, _, t_out = one_condition(co, so, ao, ELLIPSOID)
        assert not contains(co, so, t_out[0], co, 1.005 * so, ao, ELLIPSOID)
        shift = givens_product(ao, k) @ (so * np.eye(k)[0]) * 0.005
        assert not contains(co, so, t_out[0], co + shift, so, ao, ELLIPSOID)
        _, _, t_int = one_condition(co, so, ao, INTERVAL)
        grown = so.copy()
        grown[0] += 1e-4
        assert not contains(co, so, t_int[0], co, grown, ao, INTERVAL)


# ---------------------------------------------------------------- populations built by hand

def params(**kw):
    base = dict(n_max=10, beta=0.1, alpha=1.0, nu=5.0, eps0=0.01, theta_ga=50.0, tau=0.4,
                chi=1.0, mu=0.2, theta_del=20.0, delta=0.1, theta_sub=20.0, subsumption=True,
                r0=1.0, rls_delta=1000.0, rls_lambda=1.0, x0=1.0, init_fitness=0.01,
                fitness_reduction=0.1, angle_step=math.pi / 4, kind=ELLIPSOID, classic=False,
                compaction_at=-1, greedy_compaction=False, n_closest=20)
    base.update(kw)
    return Params(**base)


def population(fitness, numerosity, experience=None, set_size=None):
    n = len(fitness)
    pop = allocate(sum(numerosity) + 5, 2, 1, 1, 3)
    pop.fitness[:n] = fitness
    pop.numerosity[:n] = numerosity
    pop.experience[:n] = 100 if experience is None else experience
    pop.set_size[:n] = 1.0 if set_size is None else set_size
    pop.center[:n] = np.arange(n)[:, None] / n   # distinct conditions
    pop.meta[0], pop.meta[1] = n, sum(numerosity)
    return pop


def test_tournament_with_tau_one_always_picks_the_best_micro_fitness():
    # micro-fitness F/num: 0.2, 0.25, 0.1 -> classifier 1 wins although classifier 0 has more F
    pop = population([0.6, 0.5, 0.1], [3, 2, 1])
    mset = np.array([0, 1, 2])
    rng = np.random.default_rng(0)
    buf = np.zeros(16, np.int64)
    assert {tournament(pop, params(tau=1.0), mset, 3, buf, rng) for _ in range(50)} == {1}


def test_tournament_win_rates_match_sampling_without_replacement():
    """Five single classifiers, tau = 0.4 -> tournaments of 2: the best wins with P = 1 - C(4,2)/C(5,2)
    = 0.4, the worst never."""
    pop = population([0.5, 0.4, 0.3, 0.2, 0.1], [1] * 5)
    mset = np.arange(5)
    rng = np.random.default_rng(1)
    buf = np.zeros(16, np.int64)
    wins = np.bincount([tournament(pop, params(tau=0.4), mset, 5, buf, rng) for _ in range(20000)],
                       minlength=5) / 20000
    np.testing.assert_allclose(wins, [0.4, 0.3, 0.2, 0.1, 0.0], atol=0.015)


def test_deletion_probability_follows_the_votes():
    # vote = as * num, times mean_F / (F/num) for experienced classifiers below delta * mean_F
    fitness = np.array([1.0, 1.0, 1.0, 0.001])
    pop0 = population(fitness, [1, 1, 1, 1], experience=[100, 100, 100, 100],
                      set_size=[1.0, 2.0, 1.0, 1.0])
    mean_f = fitness.sum() / 4
    votes = np.array([1.0, 2.0, 1.0, mean_f / 0.001])
    expected = votes / votes.sum()
    rng = np.random.default_rng(2)
    counts = np.zeros(4)
    prm = params(n_max=3)
    for _ in range(4000):
        pop = population(fitness, [1, 1, 1, 1], experience=[100] * 4, set_size=[1.0, 2.0, 1.0, 1.0])
        delete_excess(pop, prm, rng, np.zeros(64))
        assert pop.meta[0] == 3 and pop.meta[1] == 3
        survivors = set(np.round(pop.center[:3, 0] * 4).astype(int))
        counts[list({0, 1, 2, 3} - survivors)[0]] += 1
    np.testing.assert_allclose(counts / counts.sum(), expected, atol=0.02)
    del pop0


def test_deletion_spares_inexperienced_classifiers_the_fitness_penalty():
    fitness = np.array([1.0, 0.001])
    rng = np.random.default_rng(3)
    deleted_low = 0
    for _ in range(2000):
        pop = population(fitness, [1, 1], experience=[100, 5])   # classifier 1 is young
        delete_excess(pop, params(n_max=1), rng, np.zeros(64))
        deleted_low += pop.fitness[0] == 1.0
    assert deleted_low / 2000 == pytest.approx(0.5, abs=0.05)


def test_deleting_from_a_macro_classifier_lowers_its_numerosity_first():
    pop = population([1.0], [4])
    delete_excess(pop, params(n_max=2), np.random.default_rng(0), np.zeros(64))
    assert pop.meta[0] == 1 and pop.numerosity[0] == 2 and pop.meta[1] == 2


def test_an_experienced_zero_fitness_classifier_is_deleted_first():
    """An experienced classifier whose fitness underflowed to 0 has an infinite vote (mean_F / 0):
    it takes the whole wheel and goes first, without a draw (the deletion raised ZeroDivisionError
    before, and a model with such a classifier could not learn on); an inexperienced one keeps its
    plain vote."""
    for seed in range(5):
        pop = population([1.0, 0.0, 1.0], [1, 1, 1], experience=[100, 100, 100])
        rng = np.random.default_rng(seed)
        delete_excess(pop, params(n_max=2), rng, np.zeros(64))
        assert pop.meta[0] == 2 and list(pop.fitness[:2]) == [1.0, 1.0]
        assert rng.random() == np.random.default_rng(seed).random()   # no draw taken
    pop = population([1.0, 0.0], [1, 1], experience=[100, 5])
    delete_excess(pop, params(n_max=1), np.random.default_rng(0), np.zeros(64))
    assert pop.meta[0] == 1 and pop.meta[1] == 1


def test_lane_sum_adds_in_four_lanes_in_a_fixed_order():
    """(l0 + l1) + (l2 + l3), lane j over the rows j, j + 4, ...; the tail goes to lane 0. Chosen
    so that this order and the row order give different sums."""
    a = np.array([1e16, 1.0, -1e16, 1.0, 3.0, 0.5, 0.25, 0.125, 7.0])
    lanes = [a[0] + a[4] + a[8], a[1] + a[5], a[2] + a[6], a[3] + a[7]]
    assert lane_sum(a, 0, 9) == (lanes[0] + lanes[1]) + (lanes[2] + lanes[3])
    assert lane_sum(a, 0, 4) == 0.0 and sum(a[:4].tolist()) == 1.0   # the row order differs
    assert lane_sum(a, 2, 3) == -1e16 and lane_sum(a, 5, 5) == 0.0


@pytest.mark.parametrize("n", [1, 3, BLOCK - 1, BLOCK, BLOCK + 1, 3 * BLOCK + 17])
def test_roulette_pick_is_the_first_row_whose_running_vote_passes_the_draw(n):
    """Against np.searchsorted over np.cumsum of the same votes, for draws away from the rows'
    boundaries (there the two orders of addition may round apart), across block boundaries."""
    g = np.random.default_rng(n)
    fitness, set_size = 0.5 + g.random(n), 1.0 + 20 * g.random(n)
    numerosity, experience = g.integers(1, 4, n), g.integers(0, 50, n)
    votes = np.zeros(votes_length(n))
    total = block_votes(fitness, set_size, numerosity, experience, n, 20.0, 0.1, 1.0, votes)
    cum = np.cumsum(votes[:n])
    assert total == pytest.approx(cum[-1], rel=1e-12)
    edges = np.concatenate([[0.0], cum])
    for point in np.concatenate([[0.0, total * (1 - 1e-9)], g.random(300) * total]):
        i = int(np.searchsorted(cum, point, side="right"))
        if min(abs(point - edges[i]), abs(edges[i + 1] - point)) > 1e-9 * total:
            assert roulette_pick(votes, n, point) == i


def test_deletion_refuses_a_short_work_array():
    pop = population([1.0] * 300, [1] * 300)
    with pytest.raises(ValueError, match="votes_length"):
        delete_excess(pop, params(n_max=299), np.random.default_rng(0), np.zeros(300))
    assert votes_length(300) == 302 and votes_length(256) == 257


@numba.njit
def _delete_excess_reference(pop, prm, rng, votes):
    """Deletion as ``deletion_vote`` states it, with every division and multiplication done."""
    n = pop.meta[0]
    total_f = 0.0
    for i in range(n):
        total_f += pop.fitness[i]
    while pop.meta[1] > prm.n_max:
        n = pop.meta[0]
        mean_f = total_f / pop.meta[1]
        acc = 0.0
        for i in range(n):
            micro_fitness = pop.fitness[i] / pop.numerosity[i]
            vote = pop.set_size[i] * pop.numerosity[i]
            if pop.experience[i] > prm.theta_del and micro_fitness < prm.delta * mean_f:
                vote *= mean_f / micro_fitness
            acc += vote
            votes[i] = acc
        point = rng.random() * acc
        victim = min(np.searchsorted(votes[:n], point, side="right"), n - 1)
        if pop.numerosity[victim] > 1:
            pop.numerosity[victim] -= 1
            pop.meta[1] -= 1
        else:
            total_f -= pop.fitness[victim]
            remove_row(pop, victim)


@pytest.mark.parametrize("weak", [0.0, 0.01, 0.3])
def test_deletion_equals_the_plain_vote_formula(weak):
    """The same victims (population and generator state afterwards) as the plain formula, with no,
    few and many weak classifiers, several deletions per call, and classifiers that are removed or
    only lose a micro-classifier."""
    g = np.random.default_rng(int(weak * 100))
    for trial in range(30):
        n = int(g.integers(5, 400))
        numerosity = g.integers(1, 4, n) * (g.random(n) < 0.3) + 1
        fitness = (0.5 + 0.5 * g.random(n)) * numerosity   # none weak ...
        fitness[g.random(n) < weak] *= 1e-4                  # ... but these, if experienced
        experience = g.integers(0, 60, n)
        set_size = g.random(n) * 30
        n_max = int(numerosity.sum() - g.integers(1, 6))
        pops = [population(fitness, numerosity, experience, set_size) for _ in range(2)]
        rngs = [np.random.default_rng(trial) for _ in range(2)]
        prm = params(n_max=n_max)
        _delete_excess_reference(pops[0], prm, rngs[0], np.zeros(n + 8))
        delete_excess(pops[1], prm, rngs[1], np.zeros(n + 8))
        for field in pops[0]._fields:
            np.testing.assert_array_equal(getattr(pops[0], field), getattr(pops[1], field))
        assert rngs[0].random() == rngs[1].random()


def test_classic_offspring_inherit_the_parents_functions_around_their_own_centre():
    """Classic XCSF predicts from [x0, x - c]: a child whose centre moved must predict, everywhere,
    the mean of what its parents predicted (one parent: exactly its function)."""
    from xcsf.evolution import inherit_weights

    rng = np.random.default_rng(3)
    k, m, x0 = 3, 2, 0.7
    weights = rng.normal(size=(3, m, k + 1))
    center = rng.uniform(size=(3, k))
    child, p1, p2 = 2, 0, 1

    def predict(i, x):
        return weights[i] @ np.concatenate([[x0], x - center[i]])

    inherit_weights(weights, center, child, p1, p2, x0)
    for x in rng.uniform(size=(20, k)):
        assert np.allclose(predict(child, x), 0.5 * (predict(p1, x) + predict(p2, x)), atol=1e-12)
    inherit_weights(weights, center, child, p2, p2, x0)
    for x in rng.uniform(size=(20, k)):
        assert np.allclose(predict(child, x), predict(p2, x), atol=1e-12)


def test_classic_mode_learns_a_linear_function_to_rounding_error():
    """Every classifier can represent a linear target exactly; offspring inherit exact functions, so
    the system error falls to rounding. Subsumption is off so that offspring enter the population
    (with it, accurate parents absorb most of them); with weights copied unchanged around a moved
    centre, the error here stays near 2e-5."""
    from xcsf import XCSF

    rng = np.random.default_rng(0)
    w = rng.normal(size=(3, 2))
    x = rng.uniform(size=(20_000, 3))
    model = XCSF(n_max=400, random_state=0, subsumption=False).fit(x, 0.3 + x @ w)
    xt = rng.uniform(size=(2000, 3))
    assert np.abs(model.predict(xt) - (0.3 + xt @ w)).mean() < 1e-9


def test_the_roulette_bisection_is_numpy_searchsorted_to_the_right():
    """``first_above`` (the deletion roulette's lookup) against ``np.searchsorted(side="right")``,
    with ties (numerosity-weighted votes repeat) and points on, below and past the values."""
    g = np.random.default_rng(5)
    for _ in range(200):
        n = int(g.integers(1, 40))
        cum = np.cumsum(g.integers(0, 3, n).astype(float))      # zeros make runs of ties
        buf = np.concatenate([cum, g.random(5) * 1e9])          # beyond n: must be ignored
        for point in (-1.0, 0.0, cum[0], cum[-1], cum[-1] + 1, g.random() * (cum[-1] + 1),
                      cum[int(g.integers(n))]):
            assert first_above(buf, n, point) == np.searchsorted(cum, point, side="right")


def test_the_small_matrix_helpers_against_numpy():
    """``identity`` is ``np.eye``; ``largest_singular_value`` (m^T m by loops, Jacobi) is numpy's
    spectral norm, for the shapes conditions have (k = 1 to 8)."""
    g = np.random.default_rng(6)
    for k in range(1, 9):
        np.testing.assert_array_equal(identity(k), np.eye(k))
        for _ in range(10):
            m = g.normal(size=(k, k)) * g.uniform(0.1, 10)
            assert largest_singular_value(m) == pytest.approx(np.linalg.norm(m, 2), rel=1e-12)
