"""Any arm of the convention, learned and controlled by the same stack: the shipped 3-D arms, their
suites, reachability, locked joints, model files that know their arm, and a hidden arm written at
test time whose trajectories are checked against MuJoCo's own kinematics of that file."""
from __future__ import annotations

import json

import mujoco
import numpy as np
import pytest

from tasks import closed_loop, paper_arm, reachability, reaching
from tasks.arm_spec import ArmSpec
from tasks.arms import model_path
from tasks.learned.forward import ArmForwardModel
from tasks.physics import hand_positions, load_physics
from tasks.postures import shrink_ranges
from tasks.training import train_arm_model

ARM4 = model_path("arm_4dof.xml")
ARM7 = model_path("arm_7dof.xml")


# --------------------------------------------------------------------------------------------------
# scale of an arm


def test_defaults_scale_with_reach_and_keep_the_papers_numbers():
    paper = ArmSpec.from_mjcf(paper_arm.MODEL_PATH)
    assert paper.scaled(0.05) == 0.05 and paper.scaled(1e-4) == 1e-4
    assert reaching.success_radius() == 0.05
    for path in (ARM4, ARM7):
        spec = ArmSpec.from_mjcf(path)
        assert spec.reach == pytest.approx(0.66)
        assert reaching.success_radius(path) == pytest.approx(0.05 * 0.66 / 3.6, rel=0.02)


def test_an_arm_file_may_set_the_controllers_damping(tmp_path):
    assert ArmSpec.from_mjcf(ARM4).controller_damping == 0.1 and ArmSpec.from_mjcf(ARM7).controller_damping is None
    from tasks.methods import get_method

    four, seven = load_physics(ARM4), load_physics(ARM7)
    for name in ("pinv", "oracle"):
        m = get_method(name)
        assert closed_loop.build_controller(m, closed_loop.arm_context(four)).damping == 0.1
        assert closed_loop.build_controller(m, closed_loop.arm_context(four), options={"damping": 0.3}).damping == 0.3
    # the controller's default
    assert closed_loop.build_controller(get_method("pinv"), closed_loop.arm_context(seven)).damping == 0.05
    bad = tmp_path / "bad.xml"
    bad.write_text(ARM4.read_text().replace('data="0.1"', 'data="-1"').replace(
        'file="scene_3d.xml"', f'file="{ARM4.parent / "scene_3d.xml"}"'))
    with pytest.raises(ValueError, match="controller_damping"):
        ArmSpec.from_mjcf(bad)


# --------------------------------------------------------------------------------------------------
# reachability


@pytest.mark.parametrize("path", [ARM4, ARM7])
def test_closest_posture_finds_the_hand_of_random_postures_and_refuses_far_goals(path):
    physics = load_physics(path)
    ranges = physics.joint_ranges_deg()
    rng = np.random.default_rng(4)
    postures = rng.uniform(ranges[:, 0], ranges[:, 1], size=(6, len(ranges)))
    goals = hand_positions(postures, physics)
    q, dist = reachability.closest_postures(goals, path)
    assert np.all(dist < 1e-6)
    np.testing.assert_allclose(hand_positions(q, physics), goals, atol=1e-6)
    assert np.all((q >= ranges[:, 0] - 1e-9) & (q <= ranges[:, 1] + 1e-9))
    _, far = reachability.closest_posture(physics.spec.anchors[0] + [0.0, 0.0, 0.9], path)
    assert far > 0.2  # 0.9 above the first joint, the arm reaches 0.66


def test_collapsed_ranges_hold_a_joint_where_it_is():
    physics = load_physics(ARM4)
    ranges = physics.joint_ranges_deg().copy()
    ranges[0] = [20.0, 20.0]  # the yaw held at 20 degrees
    goal = hand_positions([[-30.0, 40.0, 60.0, 0.0]], physics)[0]  # needs yaw -30
    q, dist = reachability.closest_posture(goal, ARM4, ranges)
    assert q[0] == 20.0
    assert dist > 0.1
    assert reaching.locked_unreachable(physics, [20.0, 0, 0, 0], goal, (0,), 0.0092)
    assert not reaching.locked_unreachable(physics, [-30.0, 0, 0, 0], goal, (0,), 0.0092)


# --------------------------------------------------------------------------------------------------
# suites


@pytest.mark.parametrize("path", [ARM4, ARM7])
def test_the_committed_suite_is_what_its_generator_gives(path, tmp_path):
    committed = reaching.suite_file(path)
    assert committed.is_file()
    regenerated = reaching.write_suite(path, tmp_path / "suite.json")
    a, b = json.loads(committed.read_text()), json.loads(regenerated.read_text())
    assert len(a) == len(b) == reaching.SUITE_SIZE
    for x, y in zip(a, b):
        for key in ("start", "goal", "goal_posture"):
            np.testing.assert_allclose(x[key], y[key], rtol=0, atol=1e-12)


@pytest.mark.parametrize("path", [ARM4, ARM7])
def test_suite_tests_lie_inside_the_border_and_their_goals_are_their_postures_hands(path):
    physics = load_physics(path)
    tests = reaching.suite_tests(0.3, path)
    lo, hi = shrink_ranges(0.3, physics.joint_ranges_deg()).T
    starts = np.array([t.start for t in tests])
    goal_postures = np.array([t.goal_posture for t in tests])
    assert np.all((starts >= lo) & (starts <= hi)) and np.all((goal_postures >= lo) & (goal_postures <= hi))
    np.testing.assert_allclose(hand_positions(goal_postures, physics), [t.goal for t in tests], atol=1e-12)
    gaps = np.linalg.norm(hand_positions(starts, physics) - [t.goal for t in tests], axis=1)
    assert np.all(gaps > reaching.success_radius(path))


def test_registered_tasks_run_the_shipped_arms_suites():
    assert {"planar", "4dof", "7dof"} <= set(reaching.SUITE)
    assert set(reaching.SUITE.tagged("3d")) == {"4dof", "7dof"}
    env = reaching.load("7dof", test=3)
    ts = env.reset()
    assert env.action_spec().shape == (7,)
    assert ts.observation["hand"].shape == (3,)
    np.testing.assert_array_equal(env.task.test.goal, reaching.suite_tests(0.3, ARM7)[3].goal)


@pytest.mark.parametrize("entry, words", [
    ({"start": [0, 0, 0], "goal": [0.3, 0.0, 0.5]}, r"'start' must be a list of 4 joint angles .*yaw"),
    ({"start": [0, 40, 60, 0], "goal": [0.3, 0.0]}, r"'goal' must be a list of 3 hand coordinates"),
    ({"start": [0, 40, 60, 0], "goal": [0.3, 0.0, 0.5], "goal_posture": [1, 2]}, r"'goal_posture' must be"),
    ({"start": [0, 40, 60, 0], "goal": [2.0, 0.0, 0.5]}, r"beyond the arm's reach 0.66"),
    ({"start": [95, 40, 60, 0], "goal": [0.3, 0.0, 0.5]}, r"yaw angle 95 degrees is outside its range"),
])
def test_tests_files_of_an_arm_are_refused_by_name(tmp_path, entry, words):
    path = tmp_path / "tests.json"
    path.write_text(json.dumps([entry]))
    with pytest.raises(ValueError, match=words):
        reaching.load_tests(path, arm=ARM4)


def test_a_test_of_another_arm_is_refused_by_the_task():
    paper_test = reaching.suite_tests(0.3)[0]
    with pytest.raises(ValueError, match=r"start has 3 joint angles, but the arm is arm_7dof.xml \(7 joints"):
        reaching.environment(test=paper_test, arm=ARM7).reset()
    with pytest.raises(ValueError, match=r"arm_4dof.xml"):
        closed_loop.run_suite(None, "oracle", [paper_test], arm=ARM4)


# --------------------------------------------------------------------------------------------------
# locked joints


def test_a_locked_joint_never_moves_and_goals_it_cuts_off_end_unreachable():
    tests = reaching.suite_tests(0.3, ARM4)[:30]
    _, free = closed_loop.run_suite(None, "oracle", tests, arm=ARM4)
    _, locked = closed_loop.run_suite(None, "oracle", tests, arm=ARM4, locked_joints=["yaw"])
    outcomes = [r["outcome"] for r in locked]
    assert "unreachable" in outcomes
    for r, t in zip(locked, tests):
        P = np.array(r["postures"])
        assert np.all(P[:, 0] == P[0, 0])  # the yaw stays where it started, to the bit of the record
        if r["outcome"] == "unreachable":
            assert r["steps"] == 0
            _, d = reachability.closest_posture(t.goal, ARM4, np.array([[t.start[0]] * 2, *load_physics(
                ARM4).joint_ranges_deg()[1:]]))
            assert d > reaching.success_radius(ARM4)
    # a goal whose goal posture has the start's yaw stays reachable with the yaw locked
    same_yaw = reaching.ReachTest(tests[0].start, hand_positions(
        [[tests[0].start[0], 30.0, 80.0, 10.0]], load_physics(ARM4))[0])
    s, (r,) = closed_loop.run_suite(None, "oracle", [same_yaw], arm=ARM4, locked_joints=[0])
    assert r["outcome"] == "reached"
    with pytest.raises(ValueError, match="cannot lock joint 'knee'"):
        closed_loop.run_suite(None, "oracle", tests[:1], arm=ARM4, locked_joints=["knee"])
    assert len(free) == len(locked)


def test_the_task_keeps_a_locked_joint_still_whatever_the_controller():
    """mink solves its IK with every joint free (it does not take the lock): the task itself zeroes
    the locked joints' commands, so the yaw stays where it started, to the bit, while the other
    joints reach the goals within reach of the locked yaw (the suite's and goals 1 degree of yaw
    away, which free mink reaches turning the yaw by 0.5-0.75 degrees)."""
    physics = load_physics(ARM4)
    suite = reaching.suite_tests(0.3, ARM4)
    off = [reaching.ReachTest(t.start, hand_positions([[t.start[0] + 1.0, 40.0, 70.0, 20.0]], physics)[0], i)
           for i, t in enumerate(suite[:40:8])]
    _, free = closed_loop.run_suite(None, "mink", off, arm=ARM4)
    assert all(np.ptp(np.array(r["postures"])[:, 0]) > 0.3 for r in free)   # mink alone turns the yaw
    for tests in (off, suite[:20]):
        _, records = closed_loop.run_suite(None, "mink", tests, arm=ARM4, locked_joints=["yaw"])
        moved = [r for r in records if r["outcome"] != "unreachable"]
        assert len(moved) >= 4 and all(r["outcome"] == "reached" and r["steps"] > 5 for r in moved)
        for r in records:
            P = np.array(r["postures"])
            assert np.all(P[:, 0] == P[0, 0])


# --------------------------------------------------------------------------------------------------
# model files know their arm


@pytest.fixture(scope="module")
def model4():
    return train_arm_model(3000, seed=1, arm=ARM4)


def test_a_model_records_its_arm_and_is_refused_on_another(model4, tmp_path):
    assert model4.arm_record["file"] == "arm_4dof.xml" and model4.n_joints == 4 and model4.hand_dims == 3
    assert model4.info["eps0"] == ArmSpec.from_mjcf(ARM4).scaled(1e-4)
    path = tmp_path / "m4.npz"
    model4.save(path)
    back = ArmForwardModel.load(path)
    assert back.arm_record == model4.arm_record and back.arm_path() == ARM4
    J, num, fit = back.jacobians(np.array([0.0, 40.0, 60.0, 0.0]))
    assert J.shape[1:] == (3, 4)
    with pytest.raises(ValueError, match=r"trained on arm_4dof.xml .* but the arm is planar_arm.xml"):
        closed_loop.run_suite(back, "pinv", reaching.suite_tests(0.3)[:1])
    with pytest.raises(ValueError, match=r"4 joint angles \(yaw, shoulder, elbow, wrist"):
        back.jacobians([0.0, 40.0, 60.0])
    from tasks.experiments.jacobian_field import check_paper_model

    with pytest.raises(ValueError, match="draws the paper's arm .* arm_4dof.xml"):
        check_paper_model(back)


def test_the_batched_engine_gives_the_sequential_records_on_a_3d_arm_with_a_lock(model4):
    tests = reaching.suite_tests(0.3, ARM4)[:12]
    for locked in ((), ("wrist",)):
        _, seq = closed_loop.run_suite(model4, "pinv", tests, arm=ARM4, engine="sequential", max_steps=150,
                                       locked_joints=locked)
        _, lock = closed_loop.run_suite(model4, "pinv", tests, arm=ARM4, engine="batched", max_steps=150,
                                        locked_joints=locked)
        assert [r["outcome"] for r in seq] == [r["outcome"] for r in lock]
        for a, b in zip(seq, lock):
            assert a["postures"] == b["postures"] and a["hand_path"] == b["hand_path"]


# --------------------------------------------------------------------------------------------------
# an arm the project has never seen


HIDDEN = """<mujoco model="hidden5">
  <compiler angle="radian"/>
  <option timestep="0.002"/>
  <worldbody>
    <body name="b0">
      <joint name="j0" type="hinge" axis="0 0 1" range="-1.2 1.6" limited="true" damping="20"/>
      <geom type="capsule" fromto="0 0 0 0.9 0 0" size="0.05"/>
      <body name="b1" pos="0.9 0 0">
        <joint name="j1" type="hinge" axis="0 0 1" range="0 2.2" limited="true" damping="10"/>
        <geom type="capsule" fromto="0 0 0 0.7 0 0" size="0.04"/>
        <body name="b2" pos="0.7 0 0">
          <joint name="j2" type="hinge" axis="0 0 1" range="-0.5 1.9" limited="true" damping="5"/>
          <geom type="capsule" fromto="0 0 0 0.6 0 0" size="0.04"/>
          <body name="b3" pos="0.6 0 0">
            <joint name="j3" type="hinge" axis="0 0 1" range="-1.0 1.4" limited="true" damping="2"/>
            <geom type="capsule" fromto="0 0 0 0.4 0 0" size="0.03"/>
            <body name="b4" pos="0.4 0 0">
              <joint name="j4" type="hinge" axis="0 0 1" range="-0.8 1.2" limited="true" damping="1"/>
              <geom type="capsule" fromto="0 0 0 0.3 0 0" size="0.03"/>
              <site name="hand" pos="0.3 0 0" size="0.03"/>
            </body>
          </body>
        </body>
      </body>
    </body>
    <body name="target" mocap="true"><site name="target" size="0.03"/></body>
  </worldbody>
  <actuator>
    <position joint="j0" kp="400" ctrlrange="-1.2 1.6"/>
    <position joint="j1" kp="200" ctrlrange="0 2.2"/>
    <position joint="j2" kp="100" ctrlrange="-0.5 1.9"/>
    <position joint="j3" kp="50" ctrlrange="-1.0 1.4"/>
    <position joint="j4" kp="20" ctrlrange="-0.8 1.2"/>
  </actuator>
</mujoco>
"""


def _mujoco_hands(path, postures_deg):
    """The hand site of ``path`` at each posture, from a model of MuJoCo's own (not the testbed's)."""
    m = mujoco.MjModel.from_xml_path(str(path))
    d = mujoco.MjData(m)
    site = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, "hand")
    out = []
    for q in np.radians(postures_deg):
        d.qpos[:] = q
        mujoco.mj_kinematics(m, d)
        out.append(d.site_xpos[site, :2].copy())
    return np.array(out)


def test_a_hidden_arm_is_read_learned_and_reached_with_mujocos_own_kinematics(tmp_path):
    path = tmp_path / "hidden5.xml"
    path.write_text(HIDDEN)
    spec = ArmSpec.from_mjcf(path)
    assert spec.n_joints == 5 and spec.hand_dims == 2 and spec.reach == pytest.approx(2.9)
    np.testing.assert_allclose(spec.ranges_deg[1], np.degrees([0.0, 2.2]))
    tests = reaching.random_tests(20, 0.3, np.random.default_rng(0), arm=path)
    assert all(t.start.shape == (5,) and t.goal.shape == (2,) for t in tests)
    model = train_arm_model(20_000, seed=0, arm=path)
    assert model.n_joints == 5 and model.arm_path() == path
    radius = reaching.success_radius(path)
    for method, floor in (("oracle", 18), ("pinv", 16)):
        s, records = closed_loop.run_suite(model, method, tests, arm=path)
        assert s["n_success"] >= floor, (method, s["outcomes"])
        for r in records:
            P, H = np.array(r["postures"]), np.array(r["hand_path"])
            np.testing.assert_allclose(_mujoco_hands(path, P), H, atol=1e-6)
            if r["success"]:
                assert np.linalg.norm(H[-1] - r["goal"]) <= radius


# --------------------------------------------------------------------------------------------------
# the commands


def test_commands_take_an_arm_and_find_a_models_arm(tmp_path, capsys):
    from tasks.cli.main import main

    model = tmp_path / "m4.npz"
    assert main(["train", "--arm", "arm_4dof", "--iterations", "2000", "--no-progress", "--out", str(model)]) == 0
    out = capsys.readouterr().out
    assert "arm: arm_4dof.xml (4 joints: yaw, shoulder, elbow, wrist; 3-D hand)" in out
    results = tmp_path / "r.json"
    assert main(["reach", "--model", str(model), "--method", "pinv", "--no-progress", "--out", str(results)]) == 0
    data = json.loads(results.read_text())
    assert data["meta"]["arm"] == "arm_4dof.xml" and data["summary"]["n_tests"] == 100
    assert len(data["tests"][0]["start"]) == 4 and len(data["tests"][0]["goal"]) == 3
    locked = tmp_path / "l.json"
    assert main(["reach", "--arm", "arm_4dof", "--method", "oracle", "--lock-joint", "yaw", "--out", str(locked)]) == 0
    outcomes = json.loads(locked.read_text())["summary"]["outcomes"]
    assert outcomes["unreachable"] > 0
    table = tmp_path / "c.json"
    assert main(["compare", "--model", str(model), "--methods", "pinv", "oracle", "--out", str(table)]) == 0
    assert [s["method"] for s in json.loads(table.read_text())["summaries"]] == ["pinv", "oracle"]
    capsys.readouterr()
    for argv, words in (
            (["reach", "--arm", "nosuch", "--method", "oracle", "--out", str(tmp_path / "x.json")],
             "not a shipped or known arm"),
            (["reach", "--arm", "arm_4dof", "--method", "oracle", "--lock-joint", "knee", "--out",
              str(tmp_path / "x.json")], "cannot lock joint 'knee'"),
            (["reach", "--model", str(model), "--arm", "arm_7dof", "--method", "pinv", "--out",
              str(tmp_path / "x.json")], "trained on arm_4dof.xml"),
            (["reach", "--arm", "arm_7dof", "--method", "oracle", "--posture-goal", "1,2", "--out",
              str(tmp_path / "x.json")], "posture_goal_deg must have shape (7,)"),
            (["reach", "--arm", "arm_7dof", "--method", "transpose", "--posture-goal", "0,0,0,60,0,0,0", "--model",
              str(model), "--out", str(tmp_path / "x.json")], "need a method with a null space")):
        assert main(argv) == 2, argv
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and err[0].startswith("xcsf-arm: error: ") and words in err[0], (words, err)
