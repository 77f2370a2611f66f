"""The planning methods on the arm (``tasks.planning``; ``plan``, ``plan-oracle`` in the registry):
the learned graph's arrays, a planned detour that reaches a border-0.1 test the greedy oracle
misses, the records and summary, and the errors of a missing model."""
import numpy as np
import pytest

from tasks import paper_arm
from tasks.closed_loop import run_suite
from tasks.methods import get_method
from tasks.physics import hand_positions
from tasks.planning import learned_graph
from tasks.suites import suite_tests

#: Border-0.1 tests the greedy oracle misses (shoulder raised, goal the all-low posture's hand).
MISSED = (18, 25)


@pytest.fixture(scope="module")
def learned_model():
    from tasks.training import train_arm_model

    return train_arm_model(20_000, seed=0, train_border=0.1)  # as tests/tasks/test_closed_loop.py


@pytest.fixture(scope="module")
def missed():
    tests = suite_tests(0.1)
    return [tests[i] for i in MISSED]


def test_the_learned_graph_is_the_models(learned_model):
    g = learned_graph(learned_model)
    assert learned_graph(learned_model) is g  # built once per model
    ranges = paper_arm.JOINT_RANGES_DEG
    assert np.all((g.postures >= ranges[:, 0]) & (g.postures <= ranges[:, 1]))
    assert len(g.postures) <= learned_model.xcsf.n_macro_ and len(g.edges) > len(g.postures)
    # a node's Jacobian is the model's (fitness-weighted) match-set mean at it
    J, num, fit = learned_model.jacobians(g.postures[7])
    assert np.allclose(g.jacobians[7], np.einsum("m,mdn->dn", fit / fit.sum(), J))
    # the hand map, integrated from predicted hand changes only, follows the true hand
    true = hand_positions(g.postures)
    err = np.linalg.norm(g.hands - g.hands.mean(0) - (true - true.mean(0)), axis=1)
    assert np.median(err) < 0.3


def test_the_graphs_ellipsoids_are_the_conditions_xcsf_matches(learned_model):
    """``condition_axes`` (what the learned graph's overlap test takes) against XCSF's own matching:
    at random postures, the classifiers whose condition holds the point by those axes are exactly the
    ones XCSF's match set holds (with R instead of R^T they differ)."""
    from tasks.planning import condition_axes

    xcsf = learned_model.xcsf
    c = xcsf.classifiers()
    assert np.abs(c["angle"]).max() > 0.1   # rotated ellipsoids (the transpose matters)
    A = condition_axes(c["rotation"], c["stretch"])
    rng = np.random.default_rng(0)
    checked = 0
    for u in rng.uniform(0.05, 0.95, size=(60, c["center"].shape[1])):
        d = np.einsum("mab,mb->ma", A, u - c["center"])
        inside = set(np.flatnonzero(np.sum(d * d, axis=1) <= 1.0).tolist())
        if not inside:
            continue   # (XCSF's match set is then the closest classifiers)
        context = xcsf.condition_low_ + u * xcsf.condition_scale_
        assert inside == set(xcsf.match_set(context).tolist())
        checked += 1
    assert checked > 40


def test_a_planned_detour_reaches_what_the_greedy_oracle_misses(learned_model, missed):
    oracle, _ = run_suite(None, "oracle", missed)
    assert oracle["n_success"] == 0
    summary, records = run_suite(learned_model, "plan", missed)
    assert summary["n_success"] == len(missed), [(r["outcome"], r["final_distance"]) for r in records]
    assert summary["detours"] == len(missed) and 0 < summary["planning_s"]["mean"] <= summary["planning_s"]["max"]
    for r in records:
        assert r["controller"]["detour"] and r["controller"]["follow_steps"] > 0
    ceiling, _ = run_suite(None, "plan-oracle", missed[:1])
    assert ceiling["n_success"] == 1


def test_the_methods_are_registered_and_need_what_they_say(learned_model, missed):
    assert get_method("plan").needs_model and get_method("plan").model_kind == "forward"
    assert not get_method("plan-oracle").needs_model
    with pytest.raises(ValueError, match="needs a forward model"):
        run_suite(None, "plan", missed)
    with pytest.raises(ValueError, match="lock"):
        run_suite(learned_model, "plan", missed, locked_joints=["wrist"])


def test_where_greedy_is_predicted_to_reach_plan_is_pinv_record_for_record(learned_model):
    tests = suite_tests(0.3)[:3]
    planned, records = run_suite(learned_model, "plan", tests)
    _, greedy = run_suite(learned_model, "pinv", tests)
    assert planned["detours"] == 0
    for r, g in zip(records, greedy):
        assert r.pop("controller")["plans"] == 0 and r == g


def test_an_adapted_model_with_a_narrowed_range_plans_in_its_own_frame(learned_model, tmp_path):
    """A model carried over to a body whose elbow range is halved keeps the frame its conditions were
    made in: its graph's nodes are the same classifiers' centres at the same postures as the original
    model's, those inside the narrowed range (mapped with the narrowed range instead, the nodes would
    sit elsewhere than their classifiers)."""
    from tasks.body_change import write_changed_arm
    from tasks.physics import load_physics

    narrow = load_physics(write_changed_arm(paper_arm.MODEL_PATH, ["range:elbow:0.5"], tmp_path / "narrow.xml"))
    adapted = learned_model.for_changed_body(narrow)
    graph = learned_graph(adapted)
    ranges = narrow.joint_ranges_deg()
    assert np.all(graph.postures >= ranges[:, 0] - 1e-9) and np.all(graph.postures <= ranges[:, 1] + 1e-9)
    original = {tuple(p) for p in np.round(learned_model.posture_conditions().postures_deg, 9)}
    adapted_nodes = {tuple(p) for p in np.round(graph.postures, 9)}
    assert adapted_nodes <= original and 0 < len(adapted_nodes) < len(original)
    q = learned_model.posture_conditions().postures_deg
    own = np.asarray(adapted.arm_record["ranges_deg"])  # the changed body's, as its file gives them
    assert len(graph.postures) == np.sum(np.all((q >= own[:, 0]) & (q <= own[:, 1]), axis=1))


def test_the_planning_methods_take_exactly_the_planners_and_the_controllers_options():
    """tasks.methods writes the planners' option names out (importing tasks.planning there would import
    MuJoCo before a command line is parsed); they must be the ones the factories take."""
    from tasks.planning import PLANNED_OPTIONS, PLANNER_OPTIONS

    for name in ("plan", "plan-oracle"):
        assert sorted(get_method(name).options) == sorted(PLANNED_OPTIONS + PLANNER_OPTIONS)
