"""The arm model against SPEC section 3, the analytic kinematics, the plant and the training samples."""

import mujoco
import numpy as np
import pytest

from tasks import paper_arm, reachability
from tasks.babbling import sample_training_data
from tasks.physics import MAX_SETTLE_STEPS, SETTLE_CHECK_EVERY, SETTLE_TOL_DEG, hand_positions, load_physics
from tasks.plant import Plant
from tasks.postures import denormalise_posture, normalise_posture, shrink_ranges, validate_posture

SPEC_RANGES = np.array([[-60.0, 150.0], [0.0, 150.0], [-10.0, 150.0]])


@pytest.fixture(scope="module")
def physics():
    return load_physics()


def random_postures(n, seed=0, ranges=SPEC_RANGES):
    return np.random.default_rng(seed).uniform(ranges[:, 0], ranges[:, 1], size=(n, 3))


# --------------------------------------------------------------------------------------------------
# the model


def test_constants_match_spec():
    np.testing.assert_array_equal(paper_arm.JOINT_RANGES_DEG, SPEC_RANGES)
    np.testing.assert_array_equal(paper_arm.LIMB_LENGTHS, [1.4, 1.4, 0.8])
    assert paper_arm.JOINT_NAMES == ("shoulder", "elbow", "wrist")
    assert paper_arm.REACH == pytest.approx(3.6)


def test_model_joints_are_limited_z_hinges_with_spec_ranges(physics):
    m = physics.model.ptr
    np.testing.assert_allclose(physics.joint_ranges_deg(), SPEC_RANGES, atol=1e-12)
    for name in paper_arm.JOINT_NAMES:
        j = m.joint(name)
        assert j.type[0] == mujoco.mjtJoint.mjJNT_HINGE
        assert m.jnt_limited[j.id]
        np.testing.assert_array_equal(j.axis, [0, 0, 1])
        act = m.actuator(name)  # position servo, ctrlrange = joint range
        assert m.actuator_trnid[act.id, 0] == j.id
        np.testing.assert_allclose(act.ctrlrange, m.jnt_range[j.id])
        assert act.gainprm[0] > 0 and act.biasprm[1] == -act.gainprm[0]  # kp (ctrl - q)
        assert m.dof_damping[m.jnt_dofadr[j.id]] > 0


def test_stretched_arm_points_along_x(physics):
    physics.set_posture([0, 0, 0])
    np.testing.assert_allclose(physics.hand_position(), [3.6, 0.0], atol=1e-12)
    physics.set_posture([90, 0, 0])
    np.testing.assert_allclose(physics.hand_position(), [0.0, 3.6], atol=1e-12)


def test_hand_site_equals_forward_kinematics_over_1000_postures():
    p = random_postures(1000)
    err = np.abs(hand_positions(p) - paper_arm.forward_kinematics(p))
    assert err.max() < 1e-9


def test_set_posture_round_trip_and_hand(physics):
    for p in random_postures(20, seed=1):
        physics.set_posture(p)
        np.testing.assert_allclose(physics.posture(), p, atol=1e-12)
        np.testing.assert_allclose(physics.hand_position(), paper_arm.forward_kinematics(p), atol=1e-9)


def test_analytic_jacobian_equals_mj_jacsite(physics):
    for p in random_postures(200, seed=2):
        physics.set_posture(p)
        np.testing.assert_allclose(physics.hand_jacobian(), paper_arm.analytic_jacobian(p), atol=1e-9)


def test_analytic_jacobian_is_per_radian_derivative_of_fk():
    p = random_postures(50, seed=3)
    h = 1e-6  # radians
    J = paper_arm.analytic_jacobian(p)
    for j in range(3):
        dp = np.zeros(3)
        dp[j] = np.degrees(h)
        fd = (paper_arm.forward_kinematics(p + dp) - paper_arm.forward_kinematics(p - dp)) / (2 * h)
        np.testing.assert_allclose(J[:, :, j], fd, atol=1e-7)


def test_kinematics_vectorised_shapes():
    assert paper_arm.forward_kinematics([0, 0, 0]).shape == (2,)
    assert paper_arm.forward_kinematics(np.zeros((7, 3))).shape == (7, 2)
    assert paper_arm.analytic_jacobian([0, 0, 0]).shape == (2, 3)
    assert paper_arm.analytic_jacobian(np.zeros((7, 3))).shape == (7, 2, 3)


def test_target_marker_moves_and_does_not_collide(physics):
    physics.set_target([1.25, -0.5])
    np.testing.assert_allclose(physics.target_position(), [1.25, -0.5])
    m = physics.model.ptr
    assert m.body_mocapid[m.body("target").id] >= 0
    assert m.opt.disableflags & mujoco.mjtDisableBit.mjDSBL_CONTACT
    assert np.all(m.geom_contype == 0) and np.all(m.geom_conaffinity == 0)


def test_the_files_own_goal_marker_is_the_one_the_tasks_move(physics):
    """The paper's arm has its goal marker (a mocap body and site 'target'): that one is moved, as
    MuJoCo places the file's site, and none is added beside it (the file compiled alone has as many
    mocap bodies and sites as the arm loaded)."""
    own = mujoco.MjModel.from_xml_path(str(paper_arm.MODEL_PATH))
    m = physics.model.ptr
    assert m.nmocap == own.nmocap == 1 and m.nsite == own.nsite
    assert physics.loaded.goal == ("target", "target") and not any("goal" in a for a in physics.loaded.added)
    physics.set_target([-0.75, 2.0])
    np.testing.assert_allclose(physics.data.ptr.site("target").xpos[:2], [-0.75, 2.0], atol=1e-12)


def test_hand_and_target_colours_are_distinct(physics):
    m = physics.model.ptr

    def rgba(site):
        mat = m.site_matid[m.site(site).id]
        return m.mat_rgba[mat] if mat >= 0 else m.site_rgba[m.site(site).id]

    hand, target = rgba("hand"), rgba("target")
    assert hand[0] > 0.8 and hand[1] < 0.3 and hand[2] < 0.3  # red
    assert target[1] > 0.7 and target[0] < 0.3 and target[2] < 0.3  # green


def test_overhead_camera_sees_whole_workspace_and_lights_cast_no_shadow(physics):
    m = physics.model.ptr
    cam = m.camera("overhead")
    height = cam.pos[2]
    half_view = height * np.tan(np.radians(m.cam_fovy[cam.id]) / 2)
    assert half_view >= paper_arm.REACH
    np.testing.assert_allclose(cam.quat, [1, 0, 0, 0])  # looking straight down
    assert m.nlight >= 1 and not np.any(m.light_castshadow)


def test_load_physics_errors(tmp_path):
    with pytest.raises(FileNotFoundError, match="missing.xml"):
        load_physics(tmp_path / "missing.xml")
    bad = tmp_path / "bad.xml"
    bad.write_text("<mujoco><worldbody><body>")
    with pytest.raises(ValueError, match="bad.xml"):
        load_physics(bad)
    tip = tmp_path / "tip.xml"
    tip.write_text(paper_arm.MODEL_PATH.read_text().replace('name="hand" class', 'name="tip" class'))
    assert str(load_physics(tip).spec.hand) == "site 'tip'"  # the one site at the chain's end
    two = tmp_path / "two.xml"
    two.write_text(paper_arm.MODEL_PATH.read_text().replace('<site name="hand" class',
                                                            '<site name="tip"/><site name="hand2" class'))
    with pytest.raises(ValueError, match="no site named 'hand'.*several sites"):
        load_physics(two)


# --------------------------------------------------------------------------------------------------
# posture utilities


def test_normalise_round_trip_and_ends():
    p = random_postures(100, seed=4)
    np.testing.assert_allclose(denormalise_posture(normalise_posture(p, SPEC_RANGES), SPEC_RANGES), p, atol=1e-12)
    np.testing.assert_allclose(normalise_posture(SPEC_RANGES.T, SPEC_RANGES), [[0, 0, 0], [1, 1, 1]])


def test_shrink_ranges():
    np.testing.assert_allclose(shrink_ranges(0.0, SPEC_RANGES), SPEC_RANGES)
    np.testing.assert_allclose(shrink_ranges(0.1, SPEC_RANGES), [[-39, 129], [15, 135], [6, 134]])
    np.testing.assert_allclose(shrink_ranges(0.3, SPEC_RANGES), [[3, 87], [45, 105], [38, 102]])
    for bad in (-0.1, 0.5, 0.7):
        with pytest.raises(ValueError, match="border"):
            shrink_ranges(bad, SPEC_RANGES)


@pytest.mark.parametrize("posture, words", [
    ([0, 160, 0], "elbow"),
    ([-61, 0, 0], "shoulder"),
    ([0, 0, float("nan")], "wrist"),
    ([0, 0], "shape"),
    ([[0, 0, 0]], "shape"),
    (["a", 0, 0], "3 numbers"),
])
def test_validate_posture_names_the_problem(posture, words):
    with pytest.raises(ValueError, match=words):
        validate_posture(posture, SPEC_RANGES, joint_names=("shoulder", "elbow", "wrist"))


def test_validate_posture_accepts_range_ends_and_round_off():
    np.testing.assert_array_equal(validate_posture([150 + 1e-12, 0, -10], SPEC_RANGES), [150, 0, -10])


def test_closest_posture_reachable_and_unreachable():
    for p in random_postures(10, seed=5):
        q, dist = reachability.closest_posture(paper_arm.forward_kinematics(p))
        assert dist < 1e-9
        assert np.all(q >= SPEC_RANGES[:, 0]) and np.all(q <= SPEC_RANGES[:, 1])
    # behind the shoulder's 150 degree limit: the stretched arm cannot swing there
    _, dist = reachability.closest_posture([-3.5, -0.5])
    assert dist > 0.3


# --------------------------------------------------------------------------------------------------
# the plant


def test_kinematic_plant_steps_and_clips(physics):
    plant = Plant("kinematic", physics=physics)
    posture, hand = plant.reset([10, 20, 30])
    np.testing.assert_allclose(posture, [10, 20, 30])
    posture, hand = plant.step([1.0, -0.5, 0.25])
    np.testing.assert_allclose(posture, [11, 19.5, 30.25], atol=1e-12)
    np.testing.assert_allclose(hand, paper_arm.forward_kinematics(posture), atol=1e-9)
    posture, _ = plant.step([500, -500, 0])  # clipped at the limits
    np.testing.assert_allclose(posture, [150, 0, 30.25], atol=1e-12)


def test_kinematic_step_is_set_posture_with_mj_forward_bit_for_bit(physics):
    """The plant's direct step (views into MjData, mj_kinematics) against the public, checked
    set_posture (mj_forward), over a walk that also runs into the limits; and step_many row by row."""
    plant = Plant("kinematic", physics=physics)
    reference = Plant("kinematic")
    rng = np.random.default_rng(4)
    posture, _ = plant.reset([10, 20, 30])
    reference.reset([10, 20, 30])
    for change in rng.normal(scale=20.0, size=(60, 3)):
        posture, hand = plant.step(change)
        wanted = np.clip(reference.posture() + change, reference.ranges_deg[:, 0], reference.ranges_deg[:, 1])
        reference.physics.set_posture(wanted)
        assert np.array_equal(posture, reference.posture())
        assert np.array_equal(hand, reference.hand_position())
    # postures as the plant reports them (degrees of MjData's radians), as reaching passes them back
    starts = np.array([reference.reset(s)[0] for s in
                       rng.uniform(paper_arm.JOINT_RANGES_DEG[:, 0], paper_arm.JOINT_RANGES_DEG[:, 1], (20, 3))])
    changes = rng.normal(scale=5.0, size=(20, 3))
    many_p, many_h = plant.step_many(starts, changes)
    for s, c, p, h in zip(starts, changes, many_p, many_h):
        reference.reset(s)
        assert np.array_equal(reference.step(c)[0], p) and np.array_equal(reference.hand_position(), h)
    with pytest.raises(ValueError, match="shape"):
        plant.step_many(starts, changes[:3])
    with pytest.raises(ValueError, match="finite"):
        plant.step_many(starts, changes * np.nan)
    with pytest.raises(ValueError, match="kinematic"):
        Plant("dynamic").step_many(starts, changes)


def test_plant_refuses_bad_input(physics):
    with pytest.raises(ValueError, match="mode"):
        Plant("teleport", physics=physics)
    plant = Plant("kinematic", physics=physics)
    with pytest.raises(ValueError, match="shoulder"):
        plant.reset([200, 0, 0])
    with pytest.raises(ValueError, match="finite"):
        plant.step([np.nan, 0, 0])
    with pytest.raises(ValueError, match="shape"):
        plant.step([1, 0])


def test_dynamic_plant_reaches_commanded_postures():
    plant = Plant("dynamic")
    start = np.array([40.0, 60.0, 50.0])
    plant.reset(start)
    rng = np.random.default_rng(6)
    wanted = start.copy()
    for change in list(rng.uniform(-1.8, 1.8, size=(5, 3))) + [np.array([30.0, -25.0, 40.0])]:
        wanted = wanted + change
        posture, hand = plant.step(wanted - plant.posture())
        np.testing.assert_allclose(posture, wanted, atol=0.01)
        assert plant.last_settle_steps < MAX_SETTLE_STEPS
        np.testing.assert_allclose(hand, paper_arm.forward_kinematics(posture), atol=1e-9)
    # a command beyond a limit ends at the limit
    posture, _ = plant.step([0, -500, 0])
    assert posture[1] == pytest.approx(0.0, abs=0.01)


#: Two links and a post in the second one's way (at about 39 degrees of the elbow; the shoulder's range
#: of +-1 degree keeps the arm from swinging round it), position servos.
BLOCKED = """<mujoco><compiler angle="degree"/><option timestep="0.002"/><worldbody>
  <geom name="post" type="box" pos=".75 .2 0" size=".03 .03 .1"/>
  <body name="upper"><joint name="shoulder" axis="0 0 1" range="-1 1" damping="1"/>
    <geom type="capsule" fromto="0 0 0 .5 0 0" size=".02"/>
    <body name="lower" pos=".5 0 0"><joint name="elbow" axis="0 0 1" range="-150 150" damping="1"/>
      <geom type="capsule" fromto="0 0 0 .4 0 0" size=".02"/><site name="hand" pos=".4 0 0"/>
    </body></body></worldbody>
  <actuator><position joint="shoulder" kp="40"/><position joint="elbow" kp="40"/></actuator></mujoco>"""


def test_a_dynamic_step_against_an_obstacle_ends_when_the_arm_rests_short_of_the_command(tmp_path):
    """Blocked by a contact the arm never reaches its command; the step ends once it rests there, not
    after MAX_SETTLE_STEPS physics steps (which made a blocked reach 20x slower)."""
    path = tmp_path / "blocked.xml"
    path.write_text(BLOCKED)
    physics = load_physics(path)
    physics.set_posture([0.0, 0.0])
    steps = physics.move(np.array([0.0, 80.0]), "dynamic")
    posture = physics.posture()
    assert 20.0 < posture[1] < 45.0  # stopped at the post
    assert steps < MAX_SETTLE_STEPS // 2
    assert np.max(np.abs(physics.data.qvel)) < 1e-2  # at rest there


#: One hinge, a position servo as slow as a heavily damped joint makes it (kp = 1, damping 0.5: the
#: slower root of I s^2 + 0.5 s + 1 a time constant of about 0.35 s), nothing in its way.
SLOW_SERVO = """<mujoco><compiler angle="degree"/><option timestep="0.002"/><worldbody>
  <body name="link"><joint name="j" axis="0 0 1" range="-90 90" damping="0.5"/>
    <geom type="capsule" fromto="0 0 0 .5 0 0" size=".02"/><site name="hand" pos=".5 0 0"/></body></worldbody>
  <actuator><position joint="j" kp="1"/></actuator></mujoco>"""


def test_a_slow_servo_free_to_move_settles_within_the_tolerance_of_its_command(tmp_path):
    """An arm slower than SETTLE_TOL_DEG per check interval that still closes in is not blocked: the
    dynamic step goes on until the arm is within SETTLE_TOL_DEG of the command (the documented rule),
    before MAX_SETTLE_STEPS (about 1250 of the 2000), at rest there."""
    path = tmp_path / "slow.xml"
    path.write_text(SLOW_SERVO)
    physics = load_physics(path)
    physics.set_posture([0.0])
    steps = physics.move(np.array([1.0]), "dynamic")
    assert abs(physics.posture()[0] - 1.0) < SETTLE_TOL_DEG
    assert steps < MAX_SETTLE_STEPS
    assert np.degrees(abs(physics.data.qvel[0])) * SETTLE_CHECK_EVERY * physics.model.opt.timestep < SETTLE_TOL_DEG


# --------------------------------------------------------------------------------------------------
# training samples


def test_sample_training_data_shapes_and_ranges():
    n = 5000
    context, change, hand_change = sample_training_data(n, 0.1, np.random.default_rng(0))
    assert context.shape == (n, 3) and change.shape == (n, 3) and hand_change.shape == (n, 2)
    assert context.min() >= 0.1 and context.max() <= 0.9  # inside the train border
    assert np.all(np.count_nonzero(change, axis=1) == 1)
    assert np.abs(change).max() <= 0.18
    assert set(np.nonzero(change)[1]) == {0, 1, 2}
    assert np.abs(change).max() > 0.17  # spans the interval


def test_sample_training_data_hand_change_is_fk_difference():
    context, change, hand_change = sample_training_data(500, 0.0, np.random.default_rng(1))
    start = denormalise_posture(context, SPEC_RANGES)
    expected = paper_arm.forward_kinematics(start + change) - paper_arm.forward_kinematics(start)
    np.testing.assert_allclose(hand_change, expected, atol=1e-9)


def test_sample_training_data_is_reproducible_and_leaves_plant_alone(physics):
    plant = Plant("kinematic", physics=physics)
    plant.reset([1, 2, 3])
    a = sample_training_data(300, 0.1, np.random.default_rng(42), plant=plant)
    b = sample_training_data(300, 0.1, np.random.default_rng(42))
    c = sample_training_data(300, 0.1, np.random.default_rng(43))
    for x, y in zip(a, b):
        np.testing.assert_array_equal(x, y)
    assert not np.array_equal(a[0], c[0])
    np.testing.assert_allclose(plant.posture(), [1, 2, 3])


def test_sample_training_data_with_dynamic_plant():
    context, change, hand_change = sample_training_data(
        5, 0.1, np.random.default_rng(2), plant=Plant("dynamic"))
    start = denormalise_posture(context, SPEC_RANGES)
    assert np.abs(change).max() <= 0.18 + 0.01
    np.testing.assert_allclose(hand_change,
                               paper_arm.forward_kinematics(start + change) - paper_arm.forward_kinematics(start),
                               atol=1e-9)


def test_sample_training_data_refuses_bad_arguments():
    with pytest.raises(TypeError, match="Generator"):
        sample_training_data(10, 0.1, 0)
    with pytest.raises(ValueError, match="border"):
        sample_training_data(10, 0.6, np.random.default_rng(0))
