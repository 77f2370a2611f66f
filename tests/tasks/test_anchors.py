"""The second ceiling, mink's differential IK (``tasks.anchors.MinkInverse``): it reaches like the
oracle on the paper's tests, each command is a 1.8-degree step toward the goal, it brings the hand of
the 3-D arms to random goals, it respects the joint limits, it stops at a local minimum, and it
refuses bad input."""
import math

import mujoco
import numpy as np
import pytest

from control.inverse import OracleInverse
from tasks import paper_arm, reaching
from tasks.anchors import MinkInverse
from tasks.arm_spec import ArmSpec
from tasks.arms import model_path
from tasks.closed_loop import run_episode, run_suite
from tasks.feeds import TrueFeed
from tasks.physics import hand_positions, load_physics
from tasks.postures import PLANT_SLACK_DEG, shrink_ranges


class Recorder:
    """A controller that passes every call on and keeps (the true Jacobian, command, hand, goal)."""

    def __init__(self, controller):
        self.controller = controller
        self.calls = []

    def reset(self):
        self.controller.reset()

    def episode_info(self):
        return None

    def __call__(self, J, num, fit, posture, hand, goal):
        u = self.controller(J, num, fit, posture, hand, goal)
        self.calls.append((J[0].copy(), u, np.asarray(hand, float), np.asarray(goal, float)))
        return u


@pytest.fixture(scope="module")
def paper_mink():
    return MinkInverse(load_physics(paper_arm.MODEL_PATH))


def _episodes(controller, tests, max_steps=reaching.DEFAULT_MAX_STEPS):
    physics = load_physics()
    return [run_episode(reaching.environment(test=t, physics=physics, max_steps=max_steps), TrueFeed(physics),
                        controller) for t in tests]


def test_reaches_the_78_tests_at_border_03_like_the_oracle(paper_mink):
    tests = reaching.suite_tests(0.3)
    recorder = Recorder(paper_mink)
    records = _episodes(recorder, tests)
    oracle, _ = run_suite(None, "oracle", tests)
    reached = [r for r in records if r["outcome"] == "reached"]
    efficiency = float(np.mean([r["path_efficiency"] for r in reached]))
    # measured: mink 78/78, path efficiency 0.99989; oracle 78/78, 0.99989
    assert len(reached) == 78 and oracle["n_success"] == 78
    assert efficiency >= 0.999 and abs(efficiency - oracle["mean_path_efficiency"]) < 1e-3
    assert len(recorder.calls) == sum(r["steps"] for r in records)
    for J, u, hand, goal in recorder.calls:
        assert np.linalg.norm(u) == pytest.approx(1.8, rel=1e-12)
        assert (J @ np.radians(u)) @ (goal - hand) > 0  # the hand moves toward the goal


def test_batched_commands_are_one_qp_per_episode_as_one_call_solves_it(paper_mink):
    """``commands`` steps episodes side by side, each by its own call: the same commands as one call
    per episode; the Jacobians it is handed are not used."""
    assert paper_mink.batched is True
    rng = np.random.default_rng(3)
    postures = rng.uniform(paper_arm.JOINT_RANGES_DEG[:, 0], paper_arm.JOINT_RANGES_DEG[:, 1], size=(4, 3))
    hands = hand_positions(postures)
    goals = hands + rng.normal(size=(4, 2))
    u, has = paper_mink.commands(np.zeros((4, 2, 3)), np.ones(4), np.ones(4), np.arange(5), postures, hands, goals)
    assert has.all() and u.shape == (4, 3)
    for a in range(4):
        np.testing.assert_array_equal(u[a], paper_mink(None, None, None, postures[a], hands[a], goals[a]))
    with pytest.raises(ValueError, match="offsets must rise from 0 to 4"):
        paper_mink.commands(np.zeros((4, 2, 3)), np.ones(4), np.ones(4), [0, 1, 5], postures, hands, goals)
    with pytest.raises(ValueError, match="postures_deg must have one row per episode"):
        paper_mink.commands(np.zeros((4, 2, 3)), np.ones(4), np.ones(4), np.arange(5), postures[:3], hands, goals)
    with pytest.raises(ValueError, match="episodes must name one episode per row"):
        paper_mink.commands(np.zeros((4, 2, 3)), np.ones(4), np.ones(4), np.arange(5), postures, hands, goals, [0])
    with pytest.raises(ValueError, match="n must be a number of episodes"):
        paper_mink.reset_episodes(-1)


def test_a_local_minimum_in_the_limits_stalls_instead_of_hopping_across_it():
    # border 0.1, test 20: shoulder and elbow end at their upper limits with the goal 3 units away;
    # the best wrist angle is a local minimum of the distance, which 1.8-degree steps hop across
    test = reaching.suite_tests(0.1)[20]
    stalled, = _episodes(MinkInverse(load_physics(paper_arm.MODEL_PATH)), [test], max_steps=300)
    hopping, = _episodes(MinkInverse(load_physics(paper_arm.MODEL_PATH), min_progress=0.0), [test], max_steps=300)
    assert stalled["outcome"] == "stalled" and stalled["steps"] < 150 and stalled["final_distance"] > 3
    assert hopping["outcome"] == "timeout"
    np.testing.assert_allclose(stalled["postures"][-1][:2], [150, 150])


def test_a_far_goal_is_asked_for_one_lookahead_at_a_time(paper_mink):
    posture = np.array([30.0, 60.0, 40.0])
    hand = hand_positions(posture[None])[0]
    way = np.array([0.6, -0.8])
    assert paper_mink.lookahead == pytest.approx(math.radians(1.8) * 3.6)
    far = paper_mink.raw_command(None, None, None, posture, hand, hand + 2.0 * way)
    near = paper_mink.raw_command(None, None, None, posture, hand, hand + paper_mink.lookahead * way)
    np.testing.assert_allclose(far, near, rtol=1e-9, atol=1e-12)
    assert paper_mink.last_progress == pytest.approx(1.0, abs=0.02)  # the QP's step gets the hand there
    whole_way = MinkInverse(load_physics(paper_arm.MODEL_PATH), lookahead=math.inf)
    assert np.linalg.norm(whole_way.raw_command(None, None, None, posture, hand,
                                                hand + 2.0 * way)) > 5 * np.linalg.norm(far)


def test_with_an_approach_a_far_goal_still_gets_a_full_step_and_a_near_one_a_fraction():
    """The lookahead-limited step stands for the whole way to the goal: approach slows the arm only
    where the goal is near (it had slowed every step to approach x a step)."""
    slow = MinkInverse(load_physics(paper_arm.MODEL_PATH), approach=0.2)
    posture = np.array([30.0, 60.0, 40.0])
    hand = hand_positions(posture[None])[0]
    way = np.array([0.6, -0.8])
    far = slow(None, None, None, posture, hand, hand + 2.0 * way)
    assert np.linalg.norm(far) == pytest.approx(1.8)
    near_goal = hand + 0.01 * way  # well within one lookahead (0.113)
    near = slow(None, None, None, posture, hand, near_goal)
    raw = slow.raw_command(None, None, None, posture, hand, near_goal)
    np.testing.assert_allclose(near, 0.2 * raw, rtol=1e-12)


def test_with_the_goal_at_hand_the_redundant_joints_turn_toward_the_middle_of_their_ranges():
    # arm_7dof: 7 joints for a 3-D hand, a 4-D null space. With the goal 0.2 mm from the hand the
    # hand task asks for almost nothing, so the command is the posture task's pull, projected onto
    # the joint changes that do not move the hand: N (middle - posture), N = I - pinv(J) J
    path = model_path("arm_7dof.xml")
    controller = MinkInverse(load_physics(path))
    model = mujoco.MjModel.from_xml_path(str(path))
    data = mujoco.MjData(model)
    middle = np.degrees(model.jnt_range.mean(axis=1))
    rng = np.random.default_rng(5)
    for _ in range(8):
        posture = rng.uniform(*shrink_ranges(0.2, np.degrees(model.jnt_range)).T)  # no limit in the way
        data.qpos[:] = np.radians(posture)
        mujoco.mj_kinematics(model, data)
        mujoco.mj_comPos(model, data)
        jac = np.zeros((3, model.nv))
        mujoco.mj_jacSite(model, data, jac, None, model.site("hand").id)
        hand = data.site_xpos[model.site("hand").id].copy()
        u = controller(None, None, None, posture, hand, hand + 1e-4)
        pull = (np.eye(7) - np.linalg.pinv(jac) @ jac) @ (middle - posture)
        assert u @ pull / (np.linalg.norm(u) * np.linalg.norm(pull)) > 0.99
        assert np.linalg.norm(jac @ np.radians(u)) < 0.01 * np.linalg.norm(jac) * np.radians(1.8)  # the hand stays


def test_the_jacobians_it_is_handed_do_not_matter(paper_mink):
    physics = load_physics()
    physics.set_posture([10.0, 80.0, 20.0])
    hand, goal = physics.hand_position(), np.array([0.5, 2.0])
    true = paper_mink(physics.hand_jacobian()[None], np.ones(1), np.ones(1), physics.posture(), hand, goal)
    junk = paper_mink(np.full((4, 2, 3), 7.0), np.ones(4), np.ones(4), physics.posture(), hand, goal)
    np.testing.assert_array_equal(true, junk)
    np.testing.assert_array_equal(true, paper_mink(None, None, None, physics.posture(), hand, goal))


def test_a_joint_at_its_limit_is_not_pushed_through_it():
    # shoulder at its upper limit, the goal further counter-clockwise about the base
    posture = np.array([150.0, 30.0, 30.0])
    hand = hand_positions(posture[None])[0]
    turn = math.radians(20.0)
    goal = np.array([[math.cos(turn), -math.sin(turn)], [math.sin(turn), math.cos(turn)]]) @ hand
    limited = MinkInverse(load_physics(paper_arm.MODEL_PATH),
                          posture_cost=0.0)  # no pull toward the middle: the limit alone
    u = limited.raw_command(None, None, None, posture, hand, goal)
    free = MinkInverse(load_physics(paper_arm.MODEL_PATH), posture_cost=0.0)
    free.limits = []
    assert free.raw_command(None, None, None, posture, hand, goal)[0] > 0.1  # without the limit it would
    assert u[0] <= 1e-9 and np.linalg.norm(u) > 0.1


def _random_reaching(path, controller, n, max_steps, rng):
    """Rate of random (start posture, goal = hand of another posture) pairs, both uniform over the
    full ranges, where applying the rescaled command to an MjData (``mj_kinematics``; postures
    clipped to the ranges) brings the hand within 0.01 m of the goal in ``max_steps`` steps."""
    model = mujoco.MjModel.from_xml_path(str(path))
    data = mujoco.MjData(model)
    hand_id = model.site("hand").id
    lo, hi = np.degrees(model.jnt_range).T
    jac = np.zeros((3, model.nv))

    def hand(posture):
        data.qpos[:] = np.radians(posture)
        mujoco.mj_kinematics(model, data)
        mujoco.mj_comPos(model, data)
        return data.site_xpos[hand_id].copy()

    reached = 0
    for _ in range(n):
        posture, goal = rng.uniform(lo, hi), hand(rng.uniform(lo, hi))
        for _ in range(max_steps):
            h = hand(posture)
            if np.linalg.norm(goal - h) <= 0.01:
                reached += 1
                break
            mujoco.mj_jacSite(model, data, jac, None, hand_id)
            u = controller(jac[None], np.ones(1), np.ones(1), posture, h, goal)
            if not u.any():
                break
            assert np.linalg.norm(u) == pytest.approx(1.8, rel=1e-12)
            posture = np.clip(posture + u, lo, hi)
    return reached / n


# measured (20 pairs, seed 7, 200 steps): arm_4dof mink 0.55, oracle 0.6; arm_7dof mink 0.9, oracle 0.85
# (100 pairs, seed 0, 300 steps: arm_4dof mink 0.60, oracle 0.60; arm_7dof mink 0.96, oracle 0.97). The 4-DOF failures
# are starts with the
# hand behind the shoulder and the goal in front: both controllers turn the yaw joint into its limit
# instead of lifting the hand over the top, a local minimum of the distance within the limits.
@pytest.mark.parametrize("name, floor", [("arm_4dof.xml", 0.5), ("arm_7dof.xml", 0.8)])
def test_brings_the_hand_of_the_3d_arms_to_random_goals(name, floor):
    path = model_path(name)
    ranges = ArmSpec.from_mjcf(path).ranges_deg
    mink_rate = _random_reaching(path, MinkInverse(load_physics(path)), 20, 200, np.random.default_rng(7))
    oracle_rate = _random_reaching(path, OracleInverse(joint_ranges_deg=ranges), 20, 200,
                                   np.random.default_rng(7))
    assert mink_rate > floor and mink_rate >= oracle_rate - 0.1, (mink_rate, oracle_rate)


_PLANAR_ARM = """<mujoco><compiler angle="degree"/><worldbody>
  <body><joint name="shoulder" axis="0 0 1" range="-60 150"/><geom type="capsule" fromto="0 0 0 {0} 0 0" size="0.01"/>
    <body pos="{0} 0 0"><joint name="elbow" axis="0 0 1" range="0 150"/>
      <geom type="capsule" fromto="0 0 0 {1} 0 0" size="0.01"/>
      <body pos="{1} 0 0"><joint name="wrist" axis="0 0 1" range="-10 150"/>
        <geom type="capsule" fromto="0 0 0 {2} 0 0" size="0.01"/><site name="hand" pos="{2} 0 0"/>
      </body></body></body>
  <body name="target" mocap="true"><site name="target"/></body></worldbody>
  <actuator><position joint="shoulder"/><position joint="elbow"/><position joint="wrist"/></actuator></mujoco>"""


def test_an_arm_k_times_smaller_gets_the_same_commands_for_goals_k_times_nearer(tmp_path):
    # lookahead, damping and the posture cost scale with the reach, so the QP is the same up to k^2
    controllers = {}
    for k in (1.0, 0.2):
        path = tmp_path / f"arm_{k}.xml"
        path.write_text(_PLANAR_ARM.format(*(k * np.array([1.4, 1.4, 0.8]))))
        controllers[k] = MinkInverse(load_physics(path))
    rng = np.random.default_rng(3)
    for _ in range(20):
        posture = rng.uniform([-60, 0, -10], [150, 150, 150])
        hand = paper_arm.forward_kinematics(posture)
        goal = paper_arm.forward_kinematics(rng.uniform([-60, 0, -10], [150, 150, 150]))
        big = controllers[1.0](None, None, None, posture, hand, goal)
        small = controllers[0.2](None, None, None, posture, 0.2 * hand, 0.2 * goal)
        np.testing.assert_allclose(small, big, rtol=1e-6, atol=1e-9)


def _mink(path=paper_arm.MODEL_PATH, **options):
    """The method 'mink' as the testbed builds it: its factory on the arm's context."""
    from tasks.closed_loop import arm_context
    from tasks.methods import get_method

    return get_method("mink").build(arm_context(load_physics(path)), **options)


def test_the_mink_method_passes_its_options_on():
    c = _mink(model_path("arm_7dof.xml"), step_deg=0.9, damping=1e-3)
    assert isinstance(c, MinkInverse) and c.spec.n_joints == 7 and c.spec.hand_dims == 3
    assert c.step_deg == 0.9 and c.damping == 1e-3
    assert _mink().spec.path == paper_arm.MODEL_PATH
    # other arms: the damping and the lookahead scale with the arm's reach (0.66 m here)
    assert c.lookahead == pytest.approx(math.radians(0.9) * 0.66)
    assert _mink(model_path("arm_7dof.xml")).damping == pytest.approx(1e-4 * (0.66 / 3.6) ** 2)
    # an arm whose file sets the controllers' damping (arm_4dof: 0.1, as pinv's and the oracle's): its square
    assert _mink(model_path("arm_4dof.xml")).damping == pytest.approx(0.1 ** 2)
    with pytest.raises(ValueError, match="takes no option 'gain'"):
        _mink(gain=2.0)


def test_mink_is_built_on_an_arm_physics():
    with pytest.raises(TypeError, match="ArmPhysics"):
        MinkInverse(paper_arm.MODEL_PATH)


@pytest.mark.parametrize("kwargs, problem", [
    ({"lookahead": 0.0}, "lookahead must be a positive number"), ({"damping": -1.0}, "damping must be a non-neg"),
    ({"damping": math.inf}, "damping must be finite"), ({"min_progress": float("nan")}, "min_progress must be"),
    ({"dt": 0.0}, "dt must be a positive"), ({"dt": "one"}, "dt must be a number"),
    ({"limit_gain": 1.5}, r"limit_gain must be in \(0, 1\]"), ({"posture_gain": -0.1},
                                                               r"posture_gain must be in \[0, 1\]"),
    ({"solver": "gurobi"}, "'gurobi' is not installed"), ({"step_deg": 0.0}, "step_deg must be a positive"),
])
def test_bad_parameters_are_refused(kwargs, problem):
    with pytest.raises(ValueError, match=problem):
        MinkInverse(load_physics(paper_arm.MODEL_PATH), **kwargs)


def test_bad_calls_are_refused_and_a_posture_a_hair_outside_is_put_on_the_limit(paper_mink):
    hand, goal = np.array([1.0, 2.0]), np.array([0.5, 2.5])
    with pytest.raises(ValueError, match=r"posture_deg must have shape \(3,\)"):
        paper_mink(None, None, None, [1.0, 2.0], hand, goal)
    with pytest.raises(ValueError, match="goal must be finite"):
        paper_mink(None, None, None, [10.0, 20.0, 30.0], hand, [np.nan, 1.0])
    with pytest.raises(ValueError, match=r"hand must have shape \(2,\)"):
        paper_mink(None, None, None, [10.0, 20.0, 30.0], [1.0, 2.0, 0.0], goal)
    with pytest.raises(ValueError, match="elbow angle 156 degrees is outside its range"):
        paper_mink(None, None, None, [10.0, 156.0, 30.0], hand, goal)
    posture = np.array([10.0, 150.0, 30.0])
    h = hand_positions(posture[None])[0]
    at_limit = paper_mink.raw_command(None, None, None, posture, h, h + [0.1, 0.0])
    beyond = paper_mink.raw_command(None, None, None, posture + [0, PLANT_SLACK_DEG / 2, 0], h, h + [0.1, 0.0])
    np.testing.assert_array_equal(at_limit, beyond)
    assert not paper_mink(None, None, None, posture, h, h).any()  # at the goal: nothing to do
