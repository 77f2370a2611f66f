"""The continuous plant (issue 25): the controller at a fixed control rate while MuJoCo integrates
in between, the arm's own actuators tracking its joint-velocity commands (tasks.drive), episodes by
rules in time (tasks.reaching), both engines giving the same records."""
import math

import numpy as np
import pytest

from tasks import reaching
from tasks.arm_spec import ArmSpec
from tasks.closed_loop import run_suite
from tasks.drive import MAX_LEAD_DEG
from tasks.physics import load_physics
from tasks.plant import Plant
from tasks.reaching import EpisodeRules, Episodes
from tasks.suites import suite_tests
from tasks.training import train_arm_model
from tests.tasks.test_arm import BLOCKED
from tests.tasks.test_foreign_arms import FINGERS


@pytest.fixture(scope="module")
def model60k():
    """The main job's model: 60k iterations, seed 0 (the paper's arm)."""
    return train_arm_model(60000, 0)


# -- the drive ------------------------------------------------------------------------------------


def test_servos_track_the_commanded_joint_speed_and_hold_where_the_commands_stop():
    """1.8 degrees per 20 ms period is 90 degrees per second: the servos (set point led by their
    (kv + b) / kp) follow the ramp, and stop on its last reference."""
    physics = load_physics()
    plant = Plant("continuous", physics, control_rate=50)
    assert physics.period_steps == 10 and physics.control_period == pytest.approx(0.02)
    start = np.array([40.0, 60.0, 50.0])
    plant.reset(start)
    for _ in range(25):
        posture, _ = plant.step([1.8, 0.0, -1.8])
    assert physics.joint_speeds() == pytest.approx([90.0, 0.0, -90.0], abs=0.5)
    assert physics.data.time == pytest.approx(0.5)
    for _ in range(25):
        posture, hand = plant.step([0.0, 0.0, 0.0])
    np.testing.assert_allclose(posture, start + [45.0, 0.0, -45.0], atol=1e-3)
    assert np.max(np.abs(physics.joint_speeds())) < 0.05  # degrees per second, 0.5 s after the last command
    np.testing.assert_allclose(hand, physics.hand_position())


def test_motors_track_through_pd_with_gravity_compensation(tmp_path):
    """An arm of torque motors (and fingers on a branch) follows a ramp at the commanded speed."""
    path = tmp_path / "fingers.xml"
    path.write_text(FINGERS)
    physics = load_physics(ArmSpec.from_mjcf(path))
    plant = Plant("continuous", physics, control_rate=50)
    plant.reset([0.0, 60.0, 0.0])
    for _ in range(40):
        plant.step([1.0, -1.0, 0.5])
    assert physics.joint_speeds() == pytest.approx([50.0, -50.0, 25.0], abs=1.0)
    assert physics.effort > 0


@pytest.mark.parametrize("timestep", [0.002, 0.02])
def test_the_motors_bandwidth_is_the_frequency_their_loop_runs_at(tmp_path, timestep):
    """One undamped hinge, a motor, a step of the reference from rest: MuJoCo's first (semi-implicit
    Euler) step moves it by dt^2 w^2 times the step, so the loop's own w shows in the motion. The
    drive's bandwidth (what the outer loop's approach is timed by) is that w: 4 Hz where the time
    step integrates it, 0.25 / dt (12.5 rad/s at dm_control's 20 ms) where it does not."""
    import mujoco

    from tasks.closed_loop import drive_bandwidth

    path = tmp_path / "one.xml"
    path.write_text(f"""<mujoco><compiler angle="degree"/><option timestep="{timestep}"/><worldbody>
  <body name="link"><joint name="j" axis="0 0 1" range="-90 90"/><geom type="capsule" fromto="0 0 0 .5 0 0" size=".02"/>
    <site name="hand" pos=".5 0 0"/></body></worldbody><actuator><motor joint="j" gear="1"/></actuator></mujoco>""")
    physics = load_physics(ArmSpec.from_mjcf(path))
    m, d = physics.model.ptr, physics.data.ptr
    physics.set_posture([0.0])
    physics.command_posture([1.0])
    mujoco.mj_step1(m, d)
    physics.drive.apply(m, d)
    mujoco.mj_step2(m, d)
    w = math.sqrt(physics.posture()[0] / 1.0) / timestep
    assert w == pytest.approx(min(2 * math.pi * 4.0, 0.25 / timestep), rel=1e-9)
    assert drive_bandwidth(physics) == pytest.approx(w, rel=1e-9)


def test_a_blocked_arm_does_not_wind_up_its_reference(tmp_path):
    """Pushing against a post, the reference stays within MAX_LEAD_DEG of the arm; the commands
    reversed, the arm leaves the post at once (no wound-up reference to unwind first)."""
    path = tmp_path / "blocked.xml"
    path.write_text(BLOCKED)
    physics = load_physics(path)
    plant = Plant("continuous", physics, control_rate=50)
    plant.reset([0.0, 0.0])
    for _ in range(100):  # 180 degrees of commands against a post at about 39
        posture, _ = plant.step([0.0, 1.8])
    assert posture[1] < 45.0
    assert np.degrees(physics.drive.reference[1]) - posture[1] <= MAX_LEAD_DEG + 1e-9
    for _ in range(5):
        before = plant.posture()[1]
        posture, _ = plant.step([0.0, -1.8])
    assert posture[1] < before  # moving away within the fifth period


def test_the_control_period_is_a_whole_number_of_physics_steps(caplog):
    physics = load_physics()  # 2 ms steps
    assert physics.set_control_rate(50) == pytest.approx(0.02) and not caplog.records
    assert physics.set_control_rate(30) == pytest.approx(0.034)  # 16.7 steps -> 17, said in a warning
    assert "make it 29.41 Hz" in caplog.text
    assert physics.set_control_rate(500) == pytest.approx(0.002)  # one step
    with pytest.raises(ValueError, match=r"1000 Hz is faster than the arm's physics .*at most 500 Hz"):
        physics.set_control_rate(1000)  # never a silent 500 Hz
    for bad in (0, -5, float("nan"), "50"):
        with pytest.raises(ValueError, match="control rate must be a positive number"):
            physics.set_control_rate(bad)


def test_an_arm_without_actuators_is_refused_for_the_continuous_plant(tmp_path):
    from tests.tasks.test_foreign_arms import BARE

    path = tmp_path / "bare.xml"
    path.write_text(BARE)
    with pytest.raises(ValueError, match="--plant continuous: .*these joints have neither"):
        Plant("continuous", load_physics(path))


# -- the rules in time ----------------------------------------------------------------------------


def _walk(rules, hands, speeds=None):
    """Episodes of one test fed a hand path (hands[0] the start), the joint speeds of each period."""
    e = Episodes(rules, np.array([[0.0, 0.0]]))
    e.begin(np.asarray(hands[:1], float))
    for k, h in enumerate(hands[1:]):
        if e.outcome[0]:
            break
        s = 10.0 if speeds is None else speeds[k]
        e.moved(np.array([0]), np.zeros((1, 2)), np.zeros((1, 2)), np.array([h], float), np.array([[s, s]]))
    return e


def test_reached_needs_the_hold_time_inside_the_radius_and_slow():
    """Radius 0.1, 0.1 s periods, hold 0.3 s (3 periods), hold speed 0.1 / 0.3 per second: passing
    through the radius fast does not count; three slow periods inside do, the time to the goal is
    when they began, the overshoot the farthest the hand went past the radius after entering."""
    rules = EpisodeRules(0.1, control_period=0.1, hold_s=0.3, time_limit_s=5.0)
    assert rules.hold_speed == pytest.approx(1 / 3) and rules.max_steps == 50
    path = [[1.0, 0.0], [0.5, 0.0], [0.0, 0.05], [-0.3, 0.0],  # in at period 2, fast, out to 0.3 (0.2 past)
            [-0.05, 0.0], [-0.04, 0.0], [-0.03, 0.0], [-0.02, 0.0], [-0.02, 0.0]]
    e = _walk(rules, path)
    assert e.outcome[0] == "reached" and e.steps[0] == 7  # slow inside from period 5: periods 5, 6, 7
    t = e.timing(0)
    assert t["time_s"] == pytest.approx(0.7) and t["time_to_goal_s"] == pytest.approx(0.5)
    assert t["overshoot"] == pytest.approx(0.2) and t["peak_joint_speed_deg_s"] == 10.0


def test_stalled_when_every_joint_is_still_short_of_the_goal_and_timeout_at_the_time_limit():
    rules = EpisodeRules(0.1, control_period=0.1, stall_s=0.25, time_limit_s=1.0)
    far = [[1.0, 0.0]] * 20
    e = _walk(rules, far, speeds=[0.5] * 20)  # slower than STILL_SPEED_DEG_S from the first period
    assert e.outcome[0] == "stalled" and e.steps[0] == 3  # 0.25 s: 3 periods
    assert e.timing(0)["overshoot"] is None and e.timing(0)["time_to_goal_s"] is None
    e = _walk(rules, far, speeds=[5.0] * 20)
    assert e.outcome[0] == "timeout" and e.steps[0] == 10


def test_the_rules_in_time_are_checked():
    for kw, word in (({"control_period": 0.0}, "control_period"), ({"control_period": 0.02, "hold_s": -1}, "hold_s"),
                     ({"control_period": 0.02, "time_limit_s": math.inf}, "time_limit_s")):
        with pytest.raises(ValueError, match=word):
            EpisodeRules(0.05, **kw)


# -- the closed loop ------------------------------------------------------------------------------


def test_the_batched_engine_gives_the_dm_control_tasks_records_bit_for_bit(model60k):
    tests = suite_tests(0.3)[::6]
    _, batched = run_suite(model60k, "pinv", tests, plant_mode="continuous", engine="batched")
    _, sequential = run_suite(model60k, "pinv", tests, plant_mode="continuous", engine="sequential")
    assert batched == sequential
    r = batched[0]
    assert {"time_s", "time_to_goal_s", "overshoot", "peak_joint_speed_deg_s", "effort"} <= set(r)
    assert r["effort"] is None  # servos: no torque counted
    assert r["steps"] * 0.02 == pytest.approx(r["time_s"])


def _without_timings(records):
    for r in records:
        r.get("controller", {}).pop("planning_s", None)
    return records


@pytest.mark.parametrize("method", ["zero", "transpose", "plan"])
def test_every_learned_forward_method_steps_in_the_fleet_as_test_after_test(model60k, method):
    """The fleet (one MjData, each test's state swapped in) gives the sequential engine's records for
    every method on a learned forward model, a planner's per-episode state included."""
    tests = suite_tests(0.1 if method == "plan" else 0.3)[::13]  # at 0.1 some tests detour, some not
    _, batched = run_suite(model60k, method, tests, plant_mode="continuous", engine="batched")
    _, sequential = run_suite(model60k, method, tests, plant_mode="continuous", engine="sequential")
    assert _without_timings(batched) == _without_timings(sequential)
    assert any(r["steps"] > 1 for r in batched)
    if method == "plan":
        assert len({r["controller"]["detour"] for r in batched}) == 2


def test_a_motor_arm_in_the_continuous_plant_both_engines(tmp_path):
    path = tmp_path / "fingers.xml"
    path.write_text(FINGERS)
    spec = ArmSpec.from_mjcf(path)
    model = train_arm_model(4000, seed=0, n_max=300, arm=spec)
    tests = reaching.random_tests(4, 0.3, np.random.default_rng(5), arm=spec)
    s, batched = run_suite(model, "pinv", tests, arm=spec, plant_mode="continuous", engine="batched")
    _, sequential = run_suite(model, "pinv", tests, arm=spec, plant_mode="continuous", engine="sequential")
    assert batched == sequential
    assert all(r["effort"] > 0 for r in batched) and s["mean_effort"] > 0


@pytest.mark.parametrize("rate", [25, 50, 100])
def test_pinv_with_the_learned_60k_model_reaches_the_papers_suite_in_continuous_time(model60k, rate):
    """The issue's floor: at 50 Hz at least 95% of the 78 tests at border 0.3 (here at 25 and 100 Hz too)."""
    summary, records = run_suite(model60k, "pinv", suite_tests(0.3), plant_mode="continuous", control_rate=rate)
    assert summary["n_success"] >= 0.95 * 78
    assert summary["mean_path_efficiency"] > 0.95
    assert all(r["time_s"] <= 10.0 + 1e-9 for r in records)
    assert summary["max_peak_joint_speed_deg_s"] <= 1.8 * rate * 1.2  # about a step per period at most


# -- learning in the continuous plant -------------------------------------------------------------


def test_babbling_in_time_samples_the_command_and_the_hand_change_over_a_period():
    from tasks.babbling import BABBLING_PERIODS, sample_training_data

    plant = Plant("continuous", load_physics(), control_rate=50)
    ctx, command, hand = sample_training_data(2 * BABBLING_PERIODS, 0.1, np.random.default_rng(0), plant=plant)
    assert ctx.shape == (50, 3) and command.shape == (50, 3) and hand.shape == (50, 2)
    assert np.all((ctx >= 0) & (ctx <= 1))
    assert 0.5 < np.max(np.linalg.norm(command, axis=1)) <= 1.8 + 1e-12  # commands of a controller's size
    assert np.all(np.linalg.norm(hand, axis=1) < 0.2)  # at most about a 1.8-degree step of the hand
    again = sample_training_data(2 * BABBLING_PERIODS, 0.1, np.random.default_rng(0), plant=plant)
    assert all(np.array_equal(a, b) for a, b in zip((ctx, command, hand), again))


def test_a_model_trained_in_the_continuous_plant_records_its_rate_and_trains_the_same_in_blocks():
    whole = train_arm_model(2000, 3, n_max=200, plant_mode="continuous", control_rate=25)
    assert whole.info["plant_mode"] == "continuous" and whole.info["control_rate"] == 25.0
    from tasks.training import continue_training, make_arm_model, sample_rng

    part = make_arm_model(3, n_max=200, plant_mode="continuous", control_rate=25)
    rng = sample_rng(3)
    continue_training(part, 1000, rng, plant_mode="continuous")
    continue_training(part, 1000, rng, plant_mode="continuous")
    np.testing.assert_array_equal(whole.predict_hand_change([40.0, 60.0, 50.0], [1.0, 0.5, -0.5]),
                                  part.predict_hand_change([40.0, 60.0, 50.0], [1.0, 0.5, -0.5]))
    with pytest.raises(ValueError, match="control_rate is the continuous plant's"):
        train_arm_model(10, 0, control_rate=25)


def test_the_feed_puts_a_posture_a_hair_past_a_limit_on_it_and_refuses_one_farther(model60k):
    from tasks.feeds import ForwardFeed

    feed = ForwardFeed(model60k)
    at_limit = feed.at(np.array([40.0, 60.0, 150.0]), None, None)
    past = feed.at(np.array([40.0, 60.0, 153.0]), None, None)  # an arm overshooting the wrist's limit
    assert all(np.array_equal(a, b) for a, b in zip(at_limit, past))
    with pytest.raises(ValueError, match="wrist angle 156 degrees is outside its range"):
        feed.at(np.array([40.0, 60.0, 156.0]), None, None)


def test_the_approach_is_slower_than_the_arms_drive(tmp_path):
    """The outer loop's time constant: 0.1 s, or four of the drive's own where that is longer (a
    slow drive asked to move faster leaves the arm circling the goal)."""
    from tasks.closed_loop import continuous_options, drive_bandwidth
    from tasks.methods import get_method

    paper = load_physics()
    bandwidth = drive_bandwidth(paper)
    assert 40.0 < bandwidth < 41.0  # the servos' sqrt(kp / M_jj): the file's 40 rad/s, the wrist's
    assert continuous_options(get_method("pinv"), 0.02, None, bandwidth)["approach"] == pytest.approx(0.2)
    path = tmp_path / "fingers.xml"
    path.write_text(FINGERS)
    motors = load_physics(ArmSpec.from_mjcf(path))
    slow = drive_bandwidth(motors)
    assert slow == pytest.approx(2 * math.pi * 4.0)  # the PD loop's 4 Hz
    assert continuous_options(get_method("oracle"), 0.02, None, slow)["approach"] == pytest.approx(0.02 / (4 / slow))
    assert continuous_options(get_method("oracle"), 0.02, {"approach": 0.5}, slow)["approach"] == 0.5
