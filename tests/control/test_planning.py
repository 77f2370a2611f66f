"""The posture-space planner on plain arrays (``control.planning``, ``control.planned``): overlap graphs
against brute force, shortest paths against a hand-computed graph, the hand map's integration, the
planner and controller on a planar 3-joint arm computed here in numpy, and bad inputs."""
import math

import numpy as np
import pytest

from control.inverse import OracleInverse
from control.planned import PlannedReach
from control.planning import (
    PostureGraph,
    PosturePlanner,
    box_overlap_edges,
    ellipsoid_overlap_edges,
    integrate_hands,
    nearest_edges,
    neighbour_edges,
    path_to,
    shortest_paths,
)


def _random_ellipsoids(rng, n, k):
    centres = rng.uniform(0, 1, (n, k))
    axes = []
    for _ in range(n):
        q, _ = np.linalg.qr(rng.normal(size=(k, k)))
        axes.append(np.diag(1 / rng.uniform(0.03, 0.25, k)) @ q.T)
    return centres, np.array(axes)


def _brute_overlap(centres, axes, scale, rng, samples=3000):
    """Pairs of which sampled points of one (scaled) ellipsoid lie in the other: proof of overlap."""
    n, k = centres.shape
    z = rng.normal(size=(samples, k))
    z *= (rng.uniform(size=(samples, 1)) ** (1 / k)) / np.linalg.norm(z, axis=1, keepdims=True)
    inv = np.linalg.inv(axes)
    points = centres[:, None] + scale * np.einsum("nab,sb->nsa", inv, z)  # points of ellipsoid i
    found = set()
    for i in range(n):
        for j in range(n):
            if i != j:
                d = np.einsum("ab,sb->sa", axes[j], points[i] - centres[j])
                if np.any(np.sum(d * d, axis=1) <= scale * scale):
                    found.add((min(i, j), max(i, j)))
    return found


@pytest.mark.parametrize("k", [2, 3])
def test_ellipsoid_overlap_matches_brute_force(k):
    rng = np.random.default_rng(k)
    centres, axes = _random_ellipsoids(rng, 30, k)
    edges = {tuple(e) for e in ellipsoid_overlap_edges(centres, axes).tolist()}
    surely = _brute_overlap(centres, axes, 0.95, rng)  # overlap even when shrunk by 5 %
    maybe = _brute_overlap(centres, axes, 1.05, rng)  # none found even when grown by 5 %: disjoint
    all_pairs = {(i, j) for i in range(30) for j in range(i + 1, 30)}
    assert len(surely) > 10 and len(all_pairs - maybe) > 100
    assert surely <= edges
    assert not (edges & (all_pairs - maybe))
    # given candidate pairs, it tests those only
    some = np.array(sorted(maybe))[:5]
    assert {tuple(e) for e in ellipsoid_overlap_edges(centres, axes, candidates=some).tolist()} <= set(map(tuple,
                                                                                                           some.tolist()))


def test_box_overlap_is_the_interval_test():
    rng = np.random.default_rng(5)
    c, h = rng.uniform(0, 1, (40, 3)), rng.uniform(0.02, 0.2, (40, 3))
    brute = {(i, j) for i in range(40) for j in range(i + 1, 40) if np.all(np.abs(c[i] - c[j]) <= h[i] + h[j])}
    assert brute and {tuple(e) for e in box_overlap_edges(c, h).tolist()} == brute


def test_shortest_path_of_a_hand_computed_graph():
    #   0 -1- 1 -1- 2        0->3 direct costs 5, via 1, 2: 1 + 1 + 1 = 3; node 4 unreachable
    #    \          |
    #     5 --- 3 -1-
    edges = np.array([[0, 1], [1, 2], [2, 3], [0, 3]])
    dist, pred = shortest_paths(5, edges, [1.0, 1.0, 1.0, 5.0], 0)
    assert dist[:4].tolist() == [0, 1, 2, 3] and math.isinf(dist[4])
    assert path_to(pred, 3) == [0, 1, 2, 3] and path_to(pred, 0) == [0]
    dist, pred = shortest_paths(5, edges, [1.0, 1.0, 1.0, 5.0], 3)  # undirected: back along the edges
    assert dist[:4].tolist() == [3, 2, 1, 0] and path_to(pred, 0) == [3, 2, 1, 0]
    dist, pred = shortest_paths(5, edges, [1.0, 1.0, 1.0, 2.5], 0)
    assert path_to(pred, 3) == [0, 3] and dist[3] == 2.5


def test_neighbour_and_nearest_edges():
    p = np.array([[0.0], [1.0], [3.0], [7.0]])
    assert neighbour_edges(p, 1).tolist() == [[0, 1], [1, 2], [2, 3]]
    full = np.array([[i, j] for i in range(4) for j in range(i + 1, 4)])
    # each node's one shortest edge: 0-1 (0 and 1), 1-2 (2), 2-3 (3)
    assert nearest_edges(p, full, 1).tolist() == [[0, 1], [1, 2], [2, 3]]


def test_hand_map_is_exact_for_a_linear_map_and_averages_paths():
    rng = np.random.default_rng(1)
    q = rng.uniform(0, 90, (50, 3))
    J = np.tile(rng.normal(size=(1, 2, 3)), (50, 1, 1))
    edges = neighbour_edges(q, 5)
    h = integrate_hands(q, J, edges)
    want = np.radians(q) @ J[0].T
    assert np.allclose(h - h[0], want - want[0], atol=1e-9)
    # a triangle whose edges disagree: least squares spreads the loop's error over its three edges
    tri = np.array([[0.0, 0, 0], [1, 0, 0], [2, 0, 0]])
    Jt = np.zeros((3, 2, 3))
    Jt[:, 0, 0] = np.degrees(1.0)  # 1 hand unit per degree along x
    Jt[2, 0, 0] = 0.0
    h = integrate_hands(tri, Jt, np.array([[0, 1], [1, 2], [0, 2]]))
    # edges say 0->1: +1, 1->2: +0.5 (trapezoid of 1 and 0), 0->2: +1; the path via 1 gives h2 = 1.5,
    # the direct edge 1; least squares: 2 h1 - h2 = 0.5, 2 h2 - h1 = 1.5, so h1 = 5/6, h2 = 7/6
    assert np.allclose(h[:, 0], [0.0, 5 / 6, 7 / 6]) and np.allclose(h[:, 1], 0.0)


# -------------------------------------------------------------------------------------------------
# a planar 3-joint arm (limbs 1.4, 1.4, 0.8, the paper's ranges) in numpy

LIMBS = np.array([1.4, 1.4, 0.8])
from tests.control._arms import PAPER_RANGES as RANGES  # noqa: E402


def fk(q_deg):
    a = np.cumsum(np.radians(np.atleast_2d(q_deg)), axis=1)
    return np.stack([np.sum(LIMBS * np.cos(a), axis=1), np.sum(LIMBS * np.sin(a), axis=1)], axis=1)


def jac(q_deg):
    a = np.cumsum(np.radians(np.atleast_2d(q_deg)), axis=1)
    dx, dy = -LIMBS * np.sin(a), LIMBS * np.cos(a)
    J = np.zeros((len(a), 2, 3))
    for j in range(3):
        J[:, 0, j], J[:, 1, j] = dx[:, j:].sum(axis=1), dy[:, j:].sum(axis=1)
    return J


@pytest.fixture(scope="module")
def arm_planner():
    rng = np.random.default_rng(0)
    q = rng.uniform(RANGES[:, 0], RANGES[:, 1], (2500, 3))
    graph = PostureGraph.build(q, jac(q), neighbour_edges((q - RANGES[:, 0]) / np.ptp(RANGES, axis=1), 10))
    one = np.ones(1)
    return PosturePlanner(graph, lambda p: (jac(p), one, one), OracleInverse(joint_ranges_deg=RANGES), RANGES, 0.05)


def _run(controller, start, goal, steps=1000):
    controller.reset()
    q = np.array(start, float)
    for _ in range(steps):
        h = fk(q)[0]
        if np.linalg.norm(h - goal) <= 0.05:
            return True, q
        u = controller(jac(q), np.ones(1), np.ones(1), q, h, goal)
        if not u.any():
            return False, q
        q = np.clip(q + u, RANGES[:, 0], RANGES[:, 1])
    return False, q


def test_the_hand_map_integrates_to_the_true_hand(arm_planner):
    h = arm_planner.graph.hands
    true = fk(arm_planner.graph.postures)
    err = np.linalg.norm(h - h.mean(0) - (true - true.mean(0)), axis=1)
    assert np.percentile(err, 95) < 0.05


def test_a_planned_detour_reaches_what_greedy_cannot(arm_planner):
    # the paper's border-0.1 test 18: shoulder raised, goal the all-low posture's hand
    start, goal = np.array([129.0, 15.0, 70.0]), fk([-39.0, 15.0, 6.0])[0]
    assert not _run(OracleInverse(joint_ranges_deg=RANGES), start, goal)[0]
    assert not arm_planner.direct_reaches(start, fk(start)[0], goal)
    plan = arm_planner.plan(start, fk(start)[0], goal)
    assert len(plan.postures) > 3 and np.allclose(plan.hands[-1], goal)
    assert np.linalg.norm(fk(plan.postures[-1])[0] - goal) < 0.1  # the plan ends at the goal
    controller = PlannedReach(arm_planner)
    assert _run(controller, start, goal)[0]
    info = controller.episode_info()
    assert info["detour"] and info["plans"] >= 1 and info["follow_steps"] > 0 and info["planning_s"] > 0


def test_without_drift_a_plan_is_followed_without_replanning():
    """A linear arm (hand = posture in radians, the model exact, the graph's hands the true ones): the
    hand is always where the plan predicts it, so following a plan never re-plans for drift (a
    drift test against the goal instead of the observed hand would re-plan from the first step)."""
    ranges = np.array([[0.0, 90.0], [0.0, 90.0]])
    g = np.linspace(0.0, 90.0, 19)
    q = np.array([[a, b] for a in g for b in g])
    one = np.ones(1)
    graph = PostureGraph.build(q, np.tile(np.eye(2), (len(q), 1, 1)), neighbour_edges(q / 90.0, 8),
                               hands=np.radians(q))
    planner = PosturePlanner(graph, lambda p: (np.eye(2)[None], one, one), OracleInverse(joint_ranges_deg=ranges),
                             ranges, 0.02)
    controller = PlannedReach(planner, always_plan=True)
    controller.reset()
    posture, goal = np.array([5.0, 80.0]), np.radians([85.0, 10.0])
    for _ in range(500):
        hand = np.radians(posture)
        if np.linalg.norm(hand - goal) <= 0.02:
            break
        posture = np.clip(posture + controller(np.eye(2)[None], one, one, posture, hand, goal), 0.0, 90.0)
    info = controller.episode_info()
    assert np.linalg.norm(np.radians(posture) - goal) <= 0.02 and info["follow_steps"] > 10
    assert info["plans"] == 1 and info["replans_drift"] == 0


def test_a_plan_ends_at_the_cheapest_node_near_the_goal():
    """Nodes on a line (a linear arm, so the hand map is exact), the goal beyond the last one: of the
    nodes within the goal tolerance the plan ends at the cheapest to reach (the nearest to the start),
    not at the one whose hand is nearest the goal."""
    q = np.stack([np.arange(8) * 10.0, np.zeros(8)], axis=1)   # postures (8, 2), 10 degrees apart
    J = np.tile(np.eye(2), (8, 1, 1))                          # hand = posture in radians
    hands = np.radians(q)
    edges = np.array([[k, k + 1] for k in range(7)])
    graph = PostureGraph.build(q, J, edges, hands=hands)
    one, ranges = np.ones(1), np.array([[-10.0, 90.0], [-10.0, 10.0]])
    planner = PosturePlanner(graph, lambda p: (np.eye(2)[None], one, one), OracleInverse(joint_ranges_deg=ranges),
                             ranges, 0.05, goal_tolerance=0.45, link=1)
    goal = hands[7] + [0.05, 0.0]
    close = [k for k in range(8) if np.linalg.norm(hands[k] - goal) <= 0.45]
    assert close == [5, 6, 7]                                  # the nearest to the goal: 7
    plan = planner.plan(q[0], hands[0], goal)
    costs = np.cumsum([0.0] + list(planner._costs))           # along the line, from node 0
    assert plan.nodes[-1] == 5 and plan.cost == pytest.approx(costs[5]) and plan.cost < costs[6]


def test_where_greedy_reaches_the_plan_method_is_greedy(arm_planner):
    start, goal = np.array([45.0, 75.0, 70.0]), fk([30.0, 60.0, 40.0])[0]
    greedy, planned = OracleInverse(joint_ranges_deg=RANGES), PlannedReach(arm_planner)
    planned.reset()
    q, h = start, fk(start)[0]
    assert np.array_equal(planned(jac(q), np.ones(1), np.ones(1), q, h, goal), greedy(jac(q), np.ones(1), np.ones(1),
                                                                                      q, h, goal))
    assert not planned.episode_info()["detour"]
    forced = PlannedReach(arm_planner, always_plan=True)
    assert _run(forced, start, goal)[0] and forced.episode_info()["detour"]


def test_bad_inputs_are_named():
    c, A = _random_ellipsoids(np.random.default_rng(0), 4, 2)
    bad = c.copy()
    bad[1, 0] = np.nan
    with pytest.raises(ValueError, match="centres contains NaN"):
        ellipsoid_overlap_edges(bad, A)
    with pytest.raises(ValueError, match="axes must have shape"):
        ellipsoid_overlap_edges(c, A[:, :1])
    with pytest.raises(ValueError, match="invertible"):
        ellipsoid_overlap_edges(c, np.zeros_like(A))
    with pytest.raises(ValueError, match="half_widths must be positive"):
        box_overlap_edges(c, -np.ones_like(c))
    with pytest.raises(ValueError, match="costs must be non-negative"):
        shortest_paths(3, [[0, 1]], [-1.0], 0)
    with pytest.raises(ValueError, match="edges must index nodes 0..2"):
        shortest_paths(3, [[0, 3]], [1.0], 0)
    with pytest.raises(ValueError, match="self-loop"):
        integrate_hands(np.zeros((3, 3)), np.zeros((3, 2, 3)), [[1, 1]])
    with pytest.raises(ValueError, match="source must be a node"):
        shortest_paths(3, [[0, 1]], [1.0], 7)
    graph = PostureGraph.build(np.zeros((2, 3)) + [[0, 0, 0], [1, 1, 1]], np.ones((2, 2, 3)), [[0, 1]])
    with pytest.raises(ValueError, match="joint_ranges_deg must be"):
        PosturePlanner(graph, jac, OracleInverse(joint_ranges_deg=RANGES), RANGES[:2], 0.05)
    with pytest.raises(ValueError, match="radius must be positive"):
        PosturePlanner(graph, jac, OracleInverse(joint_ranges_deg=RANGES), RANGES, 0.0)
    with pytest.raises(ValueError, match="jacobians must have shape"):
        PostureGraph.build(np.zeros((2, 3)), np.ones((2, 2, 4)), [[0, 1]])
    planner = PosturePlanner(graph, jac, OracleInverse(joint_ranges_deg=RANGES), RANGES, 0.05)
    with pytest.raises(ValueError, match="locked joints"):
        PlannedReach(planner, locked_joints=(1,))
    with pytest.raises(TypeError, match="PosturePlanner"):
        PlannedReach(graph)


def test_drift_off_the_plan_is_replanned_from_the_observed_hand():
    """A model 15 % off (every map scaled): its hand map drifts from the true hand along a detour,
    so the controller plans again from what it observes, and still gets there."""
    rng = np.random.default_rng(0)
    q = rng.uniform(RANGES[:, 0], RANGES[:, 1], (2500, 3))
    wrong = lambda p: 1.15 * jac(p)  # noqa: E731
    graph = PostureGraph.build(q, wrong(q), neighbour_edges((q - RANGES[:, 0]) / np.ptp(RANGES, axis=1), 10))
    one = np.ones(1)
    planner = PosturePlanner(graph, lambda p: (wrong(p), one, one), OracleInverse(joint_ranges_deg=RANGES), RANGES,
                             0.05)
    start, goal = np.array([129.0, 75.0, 70.0]), fk([-39.0, 15.0, 6.0])[0]
    controller = PlannedReach(planner)
    controller.reset()
    q, reached = start.copy(), False
    for _ in range(1000):
        h = fk(q)[0]
        if np.linalg.norm(h - goal) <= 0.05:
            reached = True
            break
        q = np.clip(q + controller(wrong(q), one, one, q, h, goal), RANGES[:, 0], RANGES[:, 1])
    assert reached and controller.episode_info()["replans_drift"] >= 1
