"""Arms as MJCF files (tasks.arm_spec): what is read from a file, the convention it must follow, and
the two 3-D arms shipped beside the paper's."""
import numpy as np
import pytest

from tasks import paper_arm
from tasks.arm_spec import ArmFileError, ArmSpec
from tasks.arms import model_path
from tasks.babbling import sample_training_data
from tasks.physics import MAX_SETTLE_STEPS, hand_positions, load_physics
from tasks.plant import Plant
from tasks.postures import denormalise_posture


def _write(tmp_path, body, name="a.xml", compiler='angle="degree"'):
    p = tmp_path / name
    p.write_text(f'<mujoco><compiler {compiler} autolimits="true"/><worldbody>{body}</worldbody></mujoco>')
    return p


CHAIN = ('<body name="l1"><joint name="j1" type="hinge" axis="0 0 1" range="-30 60"/>'
         '<geom type="capsule" fromto="0 0 0 1 0 0" size="0.05"/>'
         '<body name="l2" pos="1 0 0"><joint name="j2" type="hinge" axis="0 0 1" range="0 90"/>'
         '<geom type="capsule" fromto="0 0 0 0.5 0 0" size="0.05"/>{tip}</body></body>')
HAND = '<site name="hand" pos="0.5 0 0"/>'


def test_the_paper_arm_is_read_from_its_file():
    spec = ArmSpec.from_mjcf(paper_arm.MODEL_PATH)
    assert spec.joint_names == paper_arm.JOINT_NAMES and spec.n_joints == 3 and spec.hand_dims == 2
    np.testing.assert_allclose(spec.ranges_deg, paper_arm.JOINT_RANGES_DEG, atol=1e-12)
    np.testing.assert_allclose(spec.limb_lengths, paper_arm.LIMB_LENGTHS, atol=1e-12)
    assert spec.reach == pytest.approx(paper_arm.REACH)


@pytest.mark.parametrize("name, n", [("arm_4dof.xml", 4), ("arm_7dof.xml", 7)])
def test_the_3d_arms_follow_the_convention(name, n):
    spec = ArmSpec.from_mjcf(model_path(name))
    assert spec.n_joints == n and spec.hand_dims == 3
    assert spec.reach == pytest.approx(0.30 + 0.27 + 0.09)
    assert np.all(spec.ranges_deg[:, 1] > spec.ranges_deg[:, 0])


def test_4dof_arm_hand_is_the_yaw_and_pitch_chain():
    """MuJoCo's hand site against the KI 2009 kinematics written out: yaw about z, then three pitch
    joints in the vertical plane that the yaw turns (limbs 0.30, 0.27, 0.09 from (0, 0, 0.40))."""
    import mujoco

    m = mujoco.MjModel.from_xml_path(str(model_path("arm_4dof.xml")))
    d = mujoco.MjData(m)
    spec = ArmSpec.from_model(m)
    rng = np.random.default_rng(0)
    hand = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, "hand")
    for q in rng.uniform(spec.ranges_deg[:, 0], spec.ranges_deg[:, 1], size=(50, 4)):
        d.qpos[:] = np.radians(q)
        mujoco.mj_kinematics(m, d)
        yaw, pitch = np.radians(q[0]), np.cumsum(np.radians(q[1:]))
        r = np.array([0.30, 0.27, 0.09]) @ np.cos(pitch)
        z = 0.40 + np.array([0.30, 0.27, 0.09]) @ np.sin(pitch)
        np.testing.assert_allclose(d.site_xpos[hand], [r * np.cos(yaw), r * np.sin(yaw), z], atol=1e-12)


def test_ranges_in_radians_read_as_degrees(tmp_path):
    p = _write(tmp_path, CHAIN.format(tip=HAND).replace('range="-30 60"', 'range="-0.5 1"')
               .replace('range="0 90"', 'range="0 1.5"'), compiler='angle="radian"')
    spec = ArmSpec.from_mjcf(p)
    np.testing.assert_allclose(spec.ranges_deg, np.degrees([[-0.5, 1.0], [0.0, 1.5]]))
    assert spec.hand_dims == 2 and spec.limb_lengths.tolist() == pytest.approx([1.0, 0.5])


def test_a_tilted_axis_makes_the_hand_space_3d(tmp_path):
    spec = ArmSpec.from_mjcf(_write(tmp_path, CHAIN.format(tip=HAND).replace('axis="0 0 1" range="0 90"',
                                                                          'axis="0 1 0" range="0 90"')))
    assert spec.hand_dims == 3


@pytest.mark.parametrize("body, problem", [
    (CHAIN.format(tip=""), "no site named 'hand', and the end of the arm's chain (body 'l2') has no site and no one "
                           "jointless body"),
    (CHAIN.format(tip='<site name="a" pos="0.5 0 0"/><site name="b" pos="0.2 0 0"/>'), "several sites: give the hand "
                                                                                       "with --hand, one of a, b"),
    (CHAIN.format(tip=HAND).replace('type="hinge" axis="0 0 1" range="0 90"', 'type="slide" axis="1 0 0" range="0 1"'),
     "joint 'j2' on the chain to the hand is a slide joint"),
    ('<body name="b"><freejoint name="float"/><geom size="0.1"/>' + HAND + '</body>',
     "joint 'float' on the chain to the hand is a free joint"),
    ('<site name="hand"/>' + CHAIN.format(tip=""), "no hinge joint moves the hand (site 'hand')"),
    ('<geom size="0.1"/><site name="hand"/>', "no hinge joint moves the hand"),
])
def test_files_whose_arm_cannot_be_read_are_refused_in_one_line(tmp_path, body, problem):
    p = _write(tmp_path, body)
    with pytest.raises(ArmFileError) as e:
        ArmSpec.from_mjcf(p)
    msg = str(e.value)
    assert problem in msg and str(p) in msg and "\n" not in msg


def test_every_problem_is_named_at_once(tmp_path):
    p = _write(tmp_path, CHAIN.format(tip=HAND))
    with pytest.raises(ArmFileError) as e:
        ArmSpec.from_mjcf(p, joints=["j1", "nope", "j1"], joint_ranges={"j9": (0.0, 1.0)})
    msg = str(e.value)
    assert "'nope', which is not a joint" in msg and "'j1' twice" in msg
    assert "'j9', which is not a joint of the arm" in msg


def test_the_hand_joints_and_ranges_are_chosen_not_imposed(tmp_path):
    """Without a hand site the one site at the chain's end is the hand; a hinge on another branch is
    not part of the arm; an unlimited hinge gets [-180, 180] unless its range is given."""
    p = _write(tmp_path, CHAIN.format(tip='<site name="tip" pos="0.5 0 0"/>').replace(' range="-30 60"',
                                                                                      ' limited="false"')
               + '<body name="other"><joint name="j3" type="hinge" range="0 10"/><geom size="0.1"/></body>')
    spec = ArmSpec.from_mjcf(p)
    assert str(spec.hand) == "site 'tip'" and spec.joint_names == ("j1", "j2") and spec.held_joints == ("j3",)
    assert spec.unlimited == ("j1",) and spec.ranges_deg.tolist() == [[-180.0, 180.0], [0.0, 90.0]]
    spec = ArmSpec.from_mjcf(p, hand="l2", joint_ranges={"j1": (-90.0, 45.0)})
    assert str(spec.hand) == "body 'l2'" and spec.joint_names == ("j1",) and spec.held_joints == ("j2", "j3")
    assert spec.ranges_deg.tolist() == [[-90.0, 45.0]] and spec.limb_lengths.tolist() == pytest.approx([1.0])


def test_a_hand_on_the_first_body_leaves_the_second_joint_out(tmp_path):
    """The joints are those on the path from the world to the hand: with the hand on the first joint's
    body the arm has that joint alone, and naming the second one is refused (it cannot move the hand)."""
    p = _write(tmp_path, CHAIN.format(tip="").replace('size="0.05"/><body name="l2"',
                                                      'size="0.05"/><site name="hand" pos="1 0 0"/><body name="l2"'))
    assert ArmSpec.from_mjcf(p).joint_names == ("j1",)
    with pytest.raises(ArmFileError, match="'j2', which is not on the chain from the world to the hand"):
        ArmSpec.from_mjcf(p, joints=["j1", "j2"])


def test_a_hinge_whose_axis_runs_through_the_hand_is_not_the_arms(tmp_path):
    """A roll about the last limb's own axis, on the hand's body, cannot move the hand: it is left
    out of the arm (the joints on the last jointed body are the ones checked), and naming it is
    refused; a hinge that moves the hand stays, whatever its axis at the first body."""
    roll = '<joint name="roll" type="hinge" axis="1 0 0" range="-90 90"/>'
    p = _write(tmp_path, CHAIN.format(tip=HAND).replace('range="0 90"/>', 'range="0 90"/>' + roll))
    spec = ArmSpec.from_mjcf(p)
    assert spec.joint_names == ("j1", "j2") and spec.hand_dims == 2 and spec.held_joints == ("roll",)
    with pytest.raises(ArmFileError, match="joint 'roll' cannot move the hand"):
        ArmSpec.from_mjcf(p, joints=["j1", "j2", "roll"])


def test_a_plane_about_another_axis(tmp_path):
    """Hinges about y: the arm moves in the x-z plane, goals [x, z]; an oblique axis: a plane of its own basis."""
    about_y = CHAIN.format(tip=HAND).replace('axis="0 0 1"', 'axis="0 1 0"').replace('fromto="0 0 0 1 0 0"',
                                                                                   'fromto="0 0 0 1 0 0"')
    spec = ArmSpec.from_mjcf(_write(tmp_path, about_y))
    assert spec.hand_dims == 2 and spec.plane_axes == (0, 2) and spec.goal_names() == "[x, z]"
    oblique = CHAIN.format(tip=HAND).replace('axis="0 0 1"', 'axis="0 0.6 0.8"')
    spec = ArmSpec.from_mjcf(_write(tmp_path, oblique, name="o.xml"))
    assert spec.hand_dims == 2 and spec.plane_axes is None
    np.testing.assert_allclose(spec.plane_basis @ spec.plane_basis.T, np.eye(2), atol=1e-12)
    np.testing.assert_allclose(spec.plane_basis @ [0.0, 0.6, 0.8], 0.0, atol=1e-12)
    assert spec.limb_lengths.tolist() == pytest.approx([1.0, 0.5])


def test_missing_and_malformed_files_are_refused(tmp_path):
    with pytest.raises(ArmFileError, match="not found"):
        ArmSpec.from_mjcf(tmp_path / "none.xml")
    bad = tmp_path / "bad.xml"
    bad.write_text("<mujoco><worldbody><body>")
    with pytest.raises(ArmFileError, match="cannot load the arm model"):
        ArmSpec.from_mjcf(bad)


@pytest.mark.parametrize("name", ["arm_4dof.xml", "arm_7dof.xml"])
def test_pinv_on_the_true_jacobian_steers_the_3d_arms(name):
    """The controllers for any (M, d, n) in a closed loop on a 3-D arm: MuJoCo's hand Jacobian
    (mj_jacSite, 3 x n), the damped pseudo-inverse with the file's ranges, 1.8 degree kinematic steps;
    goals are the hands of random postures inside the ranges shrunk by 0.3, success within 1.5% of
    the reach (the paper's 0.05 of 3.6). Measured over 100 such tests: 4-DOF 80/100 (the greedy
    straight hand path runs into the joint limits, as the paper's arm does at border 0.1), 7-DOF
    100/100 (its redundancy has room to go round them)."""
    import mujoco

    from tests.control._arms import make_controller

    m = mujoco.MjModel.from_xml_path(str(model_path(name)))
    d = mujoco.MjData(m)
    spec = ArmSpec.from_model(m)
    hand = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, "hand")
    lo, hi = spec.ranges_deg.T
    inner = np.stack([lo + 0.3 * (hi - lo), hi - 0.3 * (hi - lo)], axis=1)
    ctl = make_controller("oracle", joint_ranges_deg=spec.ranges_deg)
    rng = np.random.default_rng(3)
    radius = 0.015 * spec.reach
    reached = 0

    def hand_at(q):
        d.qpos[:] = np.radians(q)
        mujoco.mj_kinematics(m, d)
        return d.site_xpos[hand].copy()

    for _ in range(20):
        start, goal_posture = rng.uniform(inner[:, 0], inner[:, 1], size=(2, spec.n_joints))
        goal = hand_at(goal_posture)
        q = start
        for _ in range(400):
            h = hand_at(q)
            if np.linalg.norm(h - goal) <= radius:
                reached += 1
                break
            mujoco.mj_comPos(m, d)
            jac = np.zeros((3, m.nv))
            mujoco.mj_jacSite(m, d, jac, None, hand)
            q = np.clip(q + ctl(jac[None], np.ones(1), np.ones(1), q, h, goal), lo, hi)
    assert reached >= (19 if name == "arm_7dof.xml" else 14), reached


@pytest.mark.parametrize("name, n", [("arm_4dof.xml", 4), ("arm_7dof.xml", 7)])
def test_the_physics_and_the_plant_take_any_arm(name, n):
    """ArmPhysics, Plant and the training samples on a 3-D arm: shapes from the file, hand positions
    from MuJoCo's site, the hand Jacobian against finite differences, one plant step as place_many
    gives it, hand changes to first order J * change."""
    physics = load_physics(model_path(name))
    assert physics.spec.n_joints == n
    rng = np.random.default_rng(1)
    lo, hi = physics.spec.ranges_deg.T
    q = rng.uniform(lo + 0.2 * (hi - lo), hi - 0.2 * (hi - lo))
    physics.set_posture(q)
    assert physics.posture().shape == (n,) and physics.hand_position().shape == (3,)
    np.testing.assert_allclose(physics.hand_position(), physics.named.data.site_xpos["hand"], atol=1e-15)
    J = physics.hand_jacobian()
    assert J.shape == (3, n)
    eps = 1e-6
    for j in range(n):
        dq = np.zeros(n)
        dq[j] = np.degrees(eps)
        up, down = hand_positions(np.array([q + dq, q - dq]), physics=physics)
        np.testing.assert_allclose((up - down) / (2 * eps), J[:, j], atol=1e-7)
    plant = Plant("kinematic", physics)
    change = rng.uniform(-1, 1, n)
    posture, hand = plant.step(change)
    P, H = plant.step_many(q[None], change[None])
    assert np.array_equal(P[0], posture) and np.array_equal(H[0], hand)
    ctx, dq, dh = sample_training_data(200, 0.1, np.random.default_rng(2), plant=Plant("kinematic", physics))
    assert ctx.shape == (200, n) and dq.shape == (200, n) and dh.shape == (200, 3)
    assert np.all((ctx >= 0) & (ctx <= 1)) and np.all(np.count_nonzero(dq, axis=1) == 1)
    postures = denormalise_posture(ctx, physics.spec.ranges_deg)
    for p, c, h in zip(postures[:20], dq[:20], dh[:20]):
        physics.set_posture(p)
        np.testing.assert_allclose(h, physics.hand_jacobian() @ np.radians(c), atol=1e-5)


def test_a_dynamic_step_reaches_the_command_on_the_7dof_arm():
    plant = Plant("dynamic", load_physics(model_path("arm_7dof.xml")))
    start = np.array([30.0, 20.0, 10.0, 60.0, 0.0, 10.0, 5.0])
    plant.reset(start)
    posture, _ = plant.step(np.full(7, 1.8 / np.sqrt(7)))
    np.testing.assert_allclose(posture, start + 1.8 / np.sqrt(7), atol=2e-3)
    assert plant.last_settle_steps < MAX_SETTLE_STEPS
