"""Arms as other projects write them (issue 24): files the testbed has never seen, written here, read
as they are (their own hand point, joints, actuators, plane), trained briefly and reached; every hand
position a run records is checked against MuJoCo's kinematics of the original file. And the arm a
model was trained on is the arm its commands use."""
import json

import mujoco
import numpy as np
import pytest

from tasks.arm_spec import ArmFileError, ArmSpec
from tasks.closed_loop import run_suite
from tasks.physics import load_physics
from tasks.reaching import random_tests
from tasks.training import train_arm_model

#: A bare chain: three hinges and a tip site, nothing else (no actuator, goal marker, camera, light).
BARE = """<mujoco><compiler angle="degree"/><worldbody>
  <body name="a"><joint name="j0" axis="0 0 1" range="-90 90"/><geom type="capsule" fromto="0 0 0 .5 0 0" size=".02"/>
    <body name="b" pos=".5 0 0"><joint name="j1" axis="0 0 1" range="0 140"/>
      <geom type="capsule" fromto="0 0 0 .4 0 0" size=".02"/>
      <body name="c" pos=".4 0 0"><joint name="j2" axis="0 0 1" range="-60 90"/>
        <geom type="capsule" fromto="0 0 0 .2 0 0" size=".02"/><site name="tip" pos=".2 0 0"/>
      </body></body></body></worldbody></mujoco>"""

#: A planar arm whose hinges turn about y (it moves in the x-z plane), beside a free-floating ball.
ABOUT_Y = """<mujoco><compiler angle="degree"/><option gravity="0 0 -9.81"/><worldbody>
  <light pos="0 0 3"/>
  <body name="ball" pos="1 1 1"><freejoint name="ball"/><geom type="sphere" size=".1"/></body>
  <body name="upper" pos="0 0 1"><joint name="shoulder" axis="0 1 0" range="-100 100"/>
    <geom type="capsule" fromto="0 0 0 .6 0 0" size=".03"/>
    <body name="lower" pos=".6 0 0"><joint name="elbow" axis="0 -1 0" range="-150 0"/>
      <geom type="capsule" fromto="0 0 0 .5 0 0" size=".03"/>
      <body name="palm" pos=".5 0 0"><joint name="wrist" axis="0 1 0" range="-80 80"/>
        <geom type="box" size=".05 .02 .02" pos=".05 0 0"/><site name="grip" pos=".15 0 0"/>
      </body></body></body></worldbody></mujoco>"""

#: An arm with fingers on a branch below its hand and torque motors on every joint.
FINGERS = """<mujoco><compiler angle="degree"/><option timestep="0.002"/><worldbody>
  <body name="l1"><joint name="s" axis="0 0 1" range="-120 120" damping=".05"/>
    <geom type="capsule" fromto="0 0 0 .3 0 0" size=".02" density="500"/>
    <body name="l2" pos=".3 0 0"><joint name="e" axis="0 0 1" range="0 150" damping=".05"/>
      <geom type="capsule" fromto="0 0 0 .25 0 0" size=".02" density="500"/>
      <body name="hand" pos=".25 0 0"><joint name="w" axis="0 0 1" range="-90 90" damping=".05"/>
        <geom type="box" size=".04 .03 .01" pos=".04 0 0" density="500"/><site name="palm" pos=".08 0 0"/>
        <body name="f1" pos=".08 .02 0"><joint name="f1" axis="0 0 1" range="0 60" damping=".01"/>
          <geom type="capsule" fromto="0 0 0 .04 0 0" size=".005"/></body>
        <body name="f2" pos=".08 -.02 0"><joint name="f2" axis="0 0 -1" range="0 60" damping=".01"/>
          <geom type="capsule" fromto="0 0 0 .04 0 0" size=".005"/></body>
      </body></body></body></worldbody>
  <actuator><motor joint="s" name="s" gear="1" ctrlrange="-5 5"/><motor joint="e" name="e" gear="1" ctrlrange="-5 5"/>
    <motor joint="w" name="w" gear="1" ctrlrange="-2 2"/><motor joint="f1" name="f1" gear="1" ctrlrange="-1 1"/>
    <motor joint="f2" name="f2" gear="1" ctrlrange="-1 1"/></actuator></mujoco>"""


def _file(tmp_path, text, name):
    path = tmp_path / name
    path.write_text(text)
    return path


def _file_hands(path, spec, postures):
    """The hand point of the ORIGINAL file (compiled by MuJoCo alone) at each posture, in the hand space."""
    m = mujoco.MjModel.from_xml_path(str(path))
    d = mujoco.MjData(m)
    qadr = [m.jnt_qposadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, n)] for n in spec.joint_names]
    out = []
    for q in postures:
        d.qpos[:] = m.qpos0
        d.qpos[qadr] = np.radians(q)
        mujoco.mj_kinematics(m, d)
        if spec.hand.kind == "site":
            xyz = d.site_xpos[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, spec.hand.name)]
        else:
            xyz = d.xpos[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, spec.hand.name)]
        out.append(spec.project(xyz))
    return np.array(out)


def _check_hands(path, spec, records):
    for r in records:
        np.testing.assert_allclose(r["hand_path"], _file_hands(path, spec, r["postures"]), atol=1e-7)


def _learn_and_reach(path, spec, plant="kinematic", tests=8):
    model = train_arm_model(4000, seed=0, n_max=300, arm=spec)
    suite = random_tests(tests, 0.3, np.random.default_rng(5), arm=spec)
    _, oracle = run_suite(None, "oracle", suite, arm=spec, plant_mode=plant, max_steps=400)
    _, pinv = run_suite(model, "pinv", suite, arm=spec, plant_mode=plant, max_steps=400)
    _check_hands(path, spec, oracle + pinv)
    return model, oracle, pinv


def test_a_bare_chain_with_a_tip_site_and_nothing_else(tmp_path):
    path = _file(tmp_path, BARE, "bare.xml")
    spec = ArmSpec.from_mjcf(path)
    assert str(spec.hand) == "site 'tip'" and spec.joint_names == ("j0", "j1", "j2") and spec.plane_axes == (0, 1)
    physics = load_physics(spec)
    assert any("goal marker" in a for a in physics.loaded.added) and any("camera" in a for a in physics.loaded.added)
    assert "goal" not in path.read_text()  # added at load time, never to the file
    model, oracle, pinv = _learn_and_reach(path, spec)
    assert sum(r["success"] for r in oracle) == len(oracle) and sum(r["success"] for r in pinv) >= len(pinv) // 2
    with pytest.raises(ValueError, match="--plant dynamic: .* these joints have neither: j0 \\(none\\)"):
        physics.check_plant("dynamic")


def test_a_planar_arm_about_another_axis_beside_a_free_floating_object(tmp_path):
    path = _file(tmp_path, ABOUT_Y, "about_y.xml")
    spec = ArmSpec.from_mjcf(path)
    assert spec.hand_dims == 2 and spec.goal_names() == "[x, z]" and spec.held_joints == ("ball",)
    assert str(spec.hand) == "site 'grip'" and spec.joint_names == ("shoulder", "elbow", "wrist")
    physics = load_physics(spec)
    physics.set_posture([10.0, -30.0, 20.0])
    ball = physics.data.qpos[:7].copy()
    np.testing.assert_array_equal(ball, physics.model.qpos0[:7])  # the object is held at its reference
    model, oracle, pinv = _learn_and_reach(path, spec)
    assert model.xcsf.n_context_ == 3  # the object's seven coordinates never enter the model's input
    assert sum(r["success"] for r in oracle) == len(oracle)
    goals = np.array([r["goal"] for r in oracle])
    assert goals.shape[1] == 2 and np.all(goals[:, 1] < 1.0 + spec.reach)  # z coordinates of the arm's plane


def test_an_arm_with_fingers_on_a_branch_and_torque_motors(tmp_path):
    path = _file(tmp_path, FINGERS, "fingers.xml")
    spec = ArmSpec.from_mjcf(path)
    assert str(spec.hand) == "site 'palm'" and spec.joint_names == ("s", "e", "w")
    assert spec.held_joints == ("f1", "f2") and [a[0] for a in spec.actuators] == ["motor"] * 3
    _, oracle, _ = _learn_and_reach(path, spec)
    assert sum(r["success"] for r in oracle) == len(oracle)
    _, oracle_dyn, pinv_dyn = _learn_and_reach(path, spec, plant="dynamic", tests=4)
    assert sum(r["success"] for r in oracle_dyn) >= 3  # the motors, driven by PD with gravity compensation


def test_commands_use_the_arm_a_model_was_trained_on(tmp_path, capsys):
    """``reach --model M --method oracle`` without --arm runs on M's arm (it once ran the paper's 78
    tests, exit 0); a model used on another arm is refused."""
    from tasks.cli.main import main

    model = tmp_path / "m4.npz"
    assert main(["train", "--arm", "arm_4dof", "--iterations", "500", "--n-max", "60", "--no-progress",
                 "--out", str(model)]) == 0
    out = tmp_path / "r.json"
    assert main(["reach", "--model", str(model), "--method", "oracle", "--max-steps", "50", "--out", str(out)]) == 0
    data = json.loads(out.read_text())
    assert data["meta"]["arm"] == "arm_4dof.xml" and data["summary"]["n_tests"] == 100
    assert len(data["tests"][0]["start"]) == 4 and data["meta"]["hand"] == "site 'hand'"
    assert data["meta"]["success_radius"] == pytest.approx(0.0092)
    capsys.readouterr()
    assert main(["reach", "--model", str(model), "--arm", "arm_7dof", "--method", "oracle",
                 "--out", str(tmp_path / "x.json")]) == 2
    assert "trained on arm_4dof.xml" in capsys.readouterr().err


def test_the_arm_command_says_what_it_reads(tmp_path, capsys):
    from tasks.cli.main import main

    path = _file(tmp_path, FINGERS, "fingers.xml")
    assert main(["arm", str(path)]) == 0
    out = capsys.readouterr().out
    for words in ("3: s [-120, 120], e [0, 150], w [-90, 90]", "site 'palm'", "goals [x, y]",
                  "motors through PD with gravity compensation", "held       f1, f2", "goal marker"):
        assert words in out, words
    assert main(["arm", str(path), "--hand", "nose", "--joints", "s,zz"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "'nose' is neither a site nor a body" in err[0] and "'zz', which is not a joint" in err[0]


def test_warnings_have_one_format(tmp_path, capsys):
    """An unlimited hinge's notice, as every warning of a command: one line ``xcsf-arm: WARNING: ...``."""
    from tasks.cli.main import main

    path = _file(tmp_path, BARE.replace('range="-90 90"', 'limited="false"'), "free.xml")
    assert main(["reach", "--arm", str(path), "--method", "oracle", "--max-steps", "20", "--tests",
                 str(_tests_file(tmp_path, path)), "--out", str(tmp_path / "r.json")]) == 0
    err = [line for line in capsys.readouterr().err.splitlines() if line.strip()]
    assert any(line.startswith("xcsf-arm: WARNING: joint 'j0' of free.xml is unlimited") for line in err), err


def _tests_file(tmp_path, arm):
    from tasks.reaching import save_tests

    path = tmp_path / "t.json"
    save_tests(random_tests(2, 0.3, np.random.default_rng(0), arm=arm), path)
    return path


def test_a_joint_count_beyond_the_limit_is_refused_before_anything_is_built(tmp_path):
    from tasks.arm_spec import MAX_ARM_JOINTS

    body = "".join(f'<body pos=".1 0 0"><joint name="j{i}" axis="0 0 1" range="-10 10"/><geom size=".01"/>'
                   for i in range(MAX_ARM_JOINTS + 1))
    path = _file(tmp_path, f"<mujoco><compiler angle='degree'/><worldbody>{body}<site name='hand' pos='.1 0 0'/>"
                           + "</body>" * (MAX_ARM_JOINTS + 1) + "</worldbody></mujoco>", "long.xml")
    with pytest.raises(ArmFileError, match=f"the arm has {MAX_ARM_JOINTS + 1} joints; the testbed takes at most"):
        ArmSpec.from_mjcf(path)


def test_log_messages_and_python_warnings_print_in_the_commands_format(capsys):
    """dm_control's import installs a handler of Python's default format ('WARNING:xcsf:...'); a
    command's messages and warnings are one line in its own format, once."""
    import logging
    import warnings

    import dm_control.mujoco  # noqa: F401 - the import that adds the other handler

    from tasks.logs import log_as

    root = logging.getLogger()
    before = list(root.handlers)
    try:
        log_as("xcsf-arm")
        logging.getLogger("xcsf").warning("compiling the kernels")
        warnings.warn("a column is out of range", UserWarning, stacklevel=1)
        err = capsys.readouterr().err.splitlines()
        assert err == ["xcsf-arm: WARNING: compiling the kernels", "xcsf-arm: WARNING: UserWarning: a column is out of "
                                                                  "range"]
    finally:
        logging.captureWarnings(False)
        for handler in list(root.handlers):
            root.removeHandler(handler)
        for handler in before:
            root.addHandler(handler)


def test_motors_without_names_drive_their_joints(tmp_path):
    """RL suites' actuators often have no name (Gymnasium's reacher): the drive finds them by index,
    not by the display name ``actuator<index>`` (which no actuator has: every command went to the
    file's last actuator, and the arm never moved)."""
    import re

    from tasks.plant import Plant

    path = _file(tmp_path, re.sub(r' name="[a-z0-9]+" gear', " gear", FINGERS), "unnamed.xml")
    spec = ArmSpec.from_mjcf(path)
    assert [a[1] for a in spec.actuators] == ["actuator0", "actuator1", "actuator2"]
    plant = Plant("dynamic", load_physics(spec))
    plant.reset([0.0, 60.0, 0.0])
    posture, _ = plant.step([1.0, -1.0, 0.5])
    np.testing.assert_allclose(posture, [1.0, 59.0, 0.5], atol=0.01)


def test_the_documented_arm_command_reads_dm_controls_manipulator_at_its_pinch_site(capsys):
    """``xcsf-arm arm dm_control:manipulator`` (docs/arms.md) reads the arm with the one choice its
    three candidate sites need, ``pinch``, which MuJoCo places where the arm's hand is."""
    from tasks.arms import named_arm
    from tasks.cli.main import main

    assert main(["arm", "dm_control:manipulator"]) == 0
    out = capsys.readouterr().out
    assert "hand: site 'pinch'" in out and "arm_root, arm_shoulder, arm_elbow, arm_wrist" in out
    path, choices = named_arm("dm_control:manipulator")
    physics = load_physics(ArmSpec.from_mjcf(path, **choices))
    physics.set_posture([10.0, 20.0, -30.0, 40.0])
    pinch = physics.data.ptr.site("pinch").xpos
    np.testing.assert_allclose(physics.hand_position(), pinch[[0, 2]], atol=1e-12)


def test_a_light_is_added_only_to_a_file_without_one(tmp_path):
    """The bare chain has no light (MuJoCo compiles it with none): one is added at load time, shining
    down on the arm; the arm beside a ball has its own, and keeps it alone."""
    for text, name in ((BARE, "bare.xml"), (ABOUT_Y, "about_y.xml")):
        path = _file(tmp_path, text, name)
        own = mujoco.MjModel.from_xml_path(str(path)).nlight
        physics = load_physics(ArmSpec.from_mjcf(path))
        m = physics.model.ptr
        assert m.nlight == max(own, 1), name
        assert any(a.startswith("light") for a in physics.loaded.added) == (own == 0), name
        assert m.light_dir[0, 2] < 0, name


def test_motors_hold_an_arm_in_the_vertical_plane_against_gravity():
    """dm_control's manipulator moves in the x-z plane, gravity along -z: in the dynamic plant its
    motors (PD with gravity compensation) hold each posture within SETTLE_TOL_DEG of the command, as
    the dynamic step promises; a PD law alone would let it sag by gravity / (M_jj w^2)."""
    from tasks.arms import named_arm
    from tasks.physics import SETTLE_TOL_DEG
    from tasks.plant import Plant

    path, choices = named_arm("dm_control:manipulator")
    physics = load_physics(ArmSpec.from_mjcf(path, **choices))
    assert physics.model.opt.gravity[2] < 0 and not np.any(physics.model.body_gravcomp)
    plant = Plant("dynamic", physics)
    for posture in ([0.0, 30.0, -40.0, 20.0], [10.0, 60.0, 30.0, -20.0]):
        plant.reset(posture)
        held, _ = plant.step(np.zeros(4))
        np.testing.assert_allclose(held, posture, rtol=0, atol=SETTLE_TOL_DEG)


@pytest.mark.parametrize("clamp", ["enable", "disable"])
def test_motors_are_never_commanded_beyond_their_control_range(tmp_path, clamp):
    """A 60-degree step asks the fingered arm's motors for far more torque than their ctrlrange
    (gear 1): what they are sent, and the force they give, stay inside the file's range, also where
    the file lets MuJoCo leave controls unclamped (``clampctrl="disable"``)."""
    text = FINGERS.replace('<option timestep="0.002"/>',
                           f'<option timestep="0.002"><flag clampctrl="{clamp}"/></option>')
    physics = load_physics(ArmSpec.from_mjcf(_file(tmp_path, text, "fingers.xml")))
    m, d = physics.model.ptr, physics.data.ptr
    ids = physics.drive.ids
    limit = m.actuator_ctrlrange[ids, 1]
    assert np.all(m.actuator_ctrlrange[ids, 0] == -limit) and np.all(m.actuator_gear[ids, 0] == 1)
    physics.set_posture([0.0, 60.0, 0.0])
    physics.command_posture([60.0, 0.0, 60.0])
    sent, force = [], []
    for _ in range(200):
        mujoco.mj_step1(m, d)
        physics.drive.apply(m, d)
        mujoco.mj_step2(m, d)
        sent.append(d.ctrl[ids].copy())
        force.append(d.actuator_force[ids].copy())
    sent, force = np.abs(sent), np.abs(force)
    assert np.all(force <= limit + 1e-12)  # the arm driven no stronger than its motors
    assert np.all(sent <= limit)  # and sent no command they do not take
    np.testing.assert_allclose(force.max(axis=0), limit)  # saturated: the test asks for more than there is
