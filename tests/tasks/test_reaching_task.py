"""The paper's 78 reaching tests, test files, and the dm_control reaching environment."""

import itertools
import json

import numpy as np
import pytest

from tasks import paper_arm, reaching
from tasks.postures import shrink_ranges
from tasks.reaching import ReachTest

# --------------------------------------------------------------------------------------------------
# the 78 tests


@pytest.mark.parametrize("border", [0.1, 0.3, 0.0, 0.2])
def test_suite_tests_are_the_papers_78(border):
    tests = reaching.suite_tests(border)
    assert len(tests) == 78
    assert [t.index for t in tests] == list(range(78))
    lo, hi = shrink_ranges(border, paper_arm.JOINT_RANGES_DEG).T
    levels = np.stack([lo, (lo + hi) / 2, hi])
    goal_postures = levels  # all-low, all-centre, all-high
    goals = paper_arm.forward_kinematics(goal_postures)
    for t in tests:
        on_grid = [np.isclose(t.start[j], levels[:, j]).any() for j in range(3)]
        assert all(on_grid), t.start
        assert not np.allclose(t.start, t.goal_posture)
        g = int(np.argmin(np.linalg.norm(goals - t.goal, axis=1)))
        np.testing.assert_allclose(t.goal, goals[g], atol=1e-9)
        np.testing.assert_allclose(t.goal_posture, goal_postures[g])
    # 26 tests per goal, and every grid posture used as a start
    for g in range(3):
        assert sum(np.allclose(t.goal, goals[g]) for t in tests) == 26
    starts = {tuple(np.round(t.start, 9)) for t in tests}
    assert starts == {tuple(np.round(levels[list(lv), [0, 1, 2]], 9))
                      for lv in itertools.product(range(3), repeat=3)}


def test_suite_tests_refuse_bad_border():
    with pytest.raises(ValueError, match="border"):
        reaching.suite_tests(0.5)


# --------------------------------------------------------------------------------------------------
# test files


def write(tmp_path, content, name="tests.json"):
    path = tmp_path / name
    path.write_text(content if isinstance(content, str) else json.dumps(content))
    return path


def test_save_and_load_tests_round_trip(tmp_path):
    tests = reaching.suite_tests(0.3)[:5]
    path = tmp_path / "t.json"
    reaching.save_tests(tests, path)
    loaded = reaching.load_tests(path)
    assert len(loaded) == 5
    for a, b in zip(tests, loaded):
        np.testing.assert_array_equal(a.start, b.start)
        np.testing.assert_array_equal(a.goal, b.goal)


GOOD = {"start": [10, 20, 30], "goal": [1.0, 1.0]}


@pytest.mark.parametrize("content, words", [
    ("not json {", "not valid JSON"),
    ({"start": [0, 0, 0], "goal": [1, 1]}, "list"),
    ([], "empty"),
    ([GOOD, {"start": [0, 0, 0]}], "test 1.*'start' and 'goal'"),
    ([GOOD, {"start": [0, 0, 0], "goal": [1, 1], "extra": 1}], "test 1.*'start' and 'goal'"),
    ([GOOD, "hello"], "test 1"),
    ([{"start": [0, 0], "goal": [1, 1]}], "test 0.*'start' must be a list of 3"),
    ([{"start": [0, 0, "a"], "goal": [1, 1]}], "test 0.*'start' must be a list of 3"),
    ([{"start": [0, 0, True], "goal": [1, 1]}], "test 0.*'start' must be a list of 3"),
    ('[{"start": [0, 0, NaN], "goal": [1, 1]}]', "test 0.*NaN"),
    ('[{"start": [0, 0, 0], "goal": [Infinity, 1]}]', "test 0.*NaN or infinity"),
    ([GOOD, GOOD, {"start": [0, 151, 0], "goal": [1, 1]}], "test 2.*elbow.*outside"),
    ([{"start": [0, 0, 0], "goal": [3.0, 3.0]}], "test 0.*beyond the arm's reach"),
    ([{"start": [0, 0, 0], "goal": [-3.5, -0.5]}], "test 0.*unreachable"),
    ([{"start": [0, 0, 0], "goal": [3.59, 0.0]}], "test 0.*already within"),
])
def test_load_tests_refuses_bad_files(tmp_path, content, words):
    with pytest.raises(ValueError, match=words):
        reaching.load_tests(write(tmp_path, content))


def test_load_tests_accepts_the_edge_of_the_workspace(tmp_path):
    (test,) = reaching.load_tests(write(tmp_path, [{"start": [10, 20, 30], "goal": [3.6, 0.0]}]))
    np.testing.assert_array_equal(test.goal, [3.6, 0.0])


def test_load_tests_missing_file(tmp_path):
    with pytest.raises(FileNotFoundError, match="nope.json"):
        reaching.load_tests(tmp_path / "nope.json")


def test_random_tests_are_reachable_and_reproducible():
    border = 0.3
    a = reaching.random_tests(20, border, np.random.default_rng(3))
    b = reaching.random_tests(20, border, np.random.default_rng(3))
    lo, hi = shrink_ranges(border, paper_arm.JOINT_RANGES_DEG).T
    assert len(a) == 20 and [t.index for t in a] == list(range(20))
    for s, t in zip(a, b):
        np.testing.assert_array_equal(s.start, t.start)
        np.testing.assert_array_equal(s.goal, t.goal)
        assert np.all(s.start >= lo) and np.all(s.start <= hi)
        assert np.all(s.goal_posture >= lo) and np.all(s.goal_posture <= hi)
        np.testing.assert_allclose(s.goal, paper_arm.forward_kinematics(s.goal_posture), atol=1e-9)
        assert np.linalg.norm(paper_arm.forward_kinematics(s.start) - s.goal) > reaching.SUCCESS_RADIUS


# --------------------------------------------------------------------------------------------------
# the environment


def far_test():
    return ReachTest(start=[3, 45, 38], goal=paper_arm.forward_kinematics([87, 105, 102]))


def test_registry():
    """One task per shipped arm, named as --arm names them; a test index goes into the arm's suite."""
    assert list(reaching.SUITE) == ["planar", "4dof", "7dof"]
    assert list(reaching.SUITE.tagged("paper")) == ["planar"]
    env = reaching.load("planar", test=5)
    assert env.task.test.goal.tolist() == reaching.suite_tests(0.3)[5].goal.tolist()
    with pytest.raises(ValueError, match="unknown task"):
        reaching.load("fly")


def test_reset_puts_arm_at_test_start_and_target_at_goal():
    test = reaching.suite_tests(0.3)[17]
    env = reaching.environment(test=test, plant_mode="kinematic")
    ts = env.reset()
    assert ts.first()
    np.testing.assert_allclose(ts.observation["posture"], test.start, atol=1e-12)
    np.testing.assert_allclose(ts.observation["target"], test.goal, atol=1e-12)
    np.testing.assert_allclose(ts.observation["hand"], paper_arm.forward_kinematics(test.start), atol=1e-9)
    np.testing.assert_allclose(ts.observation["to_target"], ts.observation["target"] - ts.observation["hand"])


def test_action_spec_is_bounded_joint_change():
    spec = reaching.environment().action_spec()
    assert spec.shape == (3,)
    np.testing.assert_array_equal(spec.minimum, -1.8)
    np.testing.assert_array_equal(spec.maximum, 1.8)


def test_kinematic_step_moves_joints_by_the_action():
    test = far_test()
    env = reaching.environment(test=test, plant_mode="kinematic")
    env.reset()
    action = np.array([1.2, -0.7, 0.4])
    ts = env.step(action)
    np.testing.assert_allclose(ts.observation["posture"], test.start + action, atol=1e-9)
    assert ts.mid() and ts.reward == 0.0 and ts.discount == 1.0
    ts = env.step([5.0, 0.0, 0.0])  # clipped to the action bound
    np.testing.assert_allclose(ts.observation["posture"], test.start + action + [1.8, 0, 0], atol=1e-9)
    ts = env.step([0.0, -1.8, 0.0])  # elbow at 44.3 -> 42.5, still inside its range
    assert ts.observation["posture"][1] == pytest.approx(45 - 0.7 - 1.8)


def test_joint_limits_clip_in_the_environment():
    env = reaching.environment(test=ReachTest(start=[149, 1, 0], goal=[1.0, 1.0]))
    env.reset()
    ts = env.step([1.8, -1.8, 0])
    np.testing.assert_allclose(ts.observation["posture"], [150, 0, 0], atol=1e-9)


def test_reward_and_termination_at_the_goal():
    start = np.array([40.0, 60.0, 50.0])
    action = np.array([1.8, 0.0, 0.0])
    test = ReachTest(start=start, goal=paper_arm.forward_kinematics(start + action))
    env = reaching.environment(test=test)
    ts = env.reset()
    assert np.linalg.norm(ts.observation["to_target"]) > reaching.SUCCESS_RADIUS
    ts = env.step(action)
    assert ts.last() and ts.reward == 1.0 and ts.discount == 0.0


def test_step_budget_ends_episode_without_success():
    env = reaching.environment(test=far_test(), max_steps=3)
    ts = env.reset()
    for _ in range(3):
        assert not ts.last()
        ts = env.step(np.array([0.1, 0.0, 0.0]))
    assert ts.last() and ts.reward == 0.0 and ts.discount == 1.0
    assert env.task.outcome == "timeout" and env.task.steps == 3 and len(env.task.postures) == 4


def test_zero_action_stalls_at_once_without_a_step():
    env = reaching.environment(test=far_test())
    env.reset()
    ts = env.step(np.zeros(3))
    assert ts.last() and ts.discount == 0.0
    assert env.task.outcome == "stalled" and env.task.steps == 0 and len(env.task.postures) == 1


def test_pushing_against_a_limit_stalls_after_stall_steps():
    start = np.array([150.0, 60.0, 50.0])  # shoulder at its upper limit
    env = reaching.environment(test=ReachTest(start=start, goal=paper_arm.forward_kinematics(np.array([0.0, 60, 50]))))
    ts = env.reset()
    n = 0
    while not ts.last():
        ts = env.step(np.array([1.8, 0.0, 0.0]))  # the clip keeps the arm where it is
        n += 1
    assert env.task.outcome == "stalled" and n == reaching.STALL_STEPS == env.task.steps


def test_decide_outcomes_order_of_rules():
    out = reaching.decide_outcomes([0.01, 0.01, 1.0, 1.0, 1.0, 1.0], [0, 5, 3, 3, 0, 0], [0, 10, 5, 10, 10, 4],
                                   0.05, 10)
    assert list(out) == ["reached", "reached", "stalled", "stalled", "timeout", ""]


def test_dynamic_step_moves_joints_by_the_action():
    test = far_test()
    env = reaching.environment(test=test, plant_mode="dynamic")
    env.reset()
    action = np.array([1.2, -0.7, 0.4])
    ts = env.step(action)
    np.testing.assert_allclose(ts.observation["posture"], test.start + action, atol=0.01)
    np.testing.assert_allclose(ts.observation["hand"], paper_arm.forward_kinematics(ts.observation["posture"]),
                               atol=1e-9)


@pytest.mark.parametrize("mode", ["kinematic", "dynamic"])
def test_true_jacobian_pseudo_inverse_reaches_goals_in_the_dm_env_loop(mode):
    """The loop's ceiling (SPEC section 3): with the true Jacobian every test succeeds at border 0.3."""
    tests = reaching.suite_tests(0.3)
    tests = tests if mode == "kinematic" else tests[::13]
    for test in tests:
        env = reaching.environment(test=test, plant_mode=mode)
        ts = env.reset()
        while not ts.last():
            u = np.linalg.pinv(env.physics.hand_jacobian()) @ ts.observation["to_target"]
            ts = env.step(1.8 * u / np.linalg.norm(u))
        assert ts.discount == 0.0 and ts.reward == 1.0, test.index
