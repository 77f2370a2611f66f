"""The body changes and XCSF learns while acting (issue 14 item 2): the changed MJCF has the change
(checked against MuJoCo's own kinematics of the written file), a model carried over keeps its frame,
learning from movements changes the model and lowers its error on the new body, bad changes are
refused by name, and the command runs end to end."""
from __future__ import annotations

import json

import mujoco
import numpy as np
import pytest

from tasks import adapt, paper_arm, reaching, training
from tasks.arm_spec import ArmSpec
from tasks.arms import model_path
from tasks.babbling import sample_training_data
from tasks.body_change import parse_change, write_changed_arm
from tasks.cli.main import main
from tasks.learned.forward import ArmForwardModel
from tasks.learned.record import CONTEXT_RANGES_KEY
from tasks.physics import hand_positions, load_physics
from tasks.plant import Plant
from tasks.postures import denormalise_posture, normalise_posture
from xcsf.retune import set_learning_params

PAPER = paper_arm.MODEL_PATH
ARM4 = model_path("arm_4dof.xml")


@pytest.fixture(scope="module")
def base():
    """A small model of the paper's arm (the kernels every arm test compiles)."""
    return training.train_arm_model(20_000, 0, n_max=1600)


def _hands(path, postures_deg):
    """MuJoCo's hand site for postures, from the file itself (not through the testbed)."""
    m = mujoco.MjModel.from_xml_path(str(path))
    d = mujoco.MjData(m)
    site = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, "hand")
    out = []
    for p in postures_deg:
        d.qpos[:] = np.radians(p)
        mujoco.mj_kinematics(m, d)
        out.append(d.site_xpos[site, :2].copy())
    return np.array(out)


def _planar_hand(postures_deg, limbs):
    phi = np.cumsum(np.radians(postures_deg), axis=-1)
    return np.stack([np.cos(phi) @ limbs, np.sin(phi) @ limbs], axis=-1)


# --------------------------------------------------------------------------------------------------
# the changed MJCF


@pytest.mark.parametrize("change, limbs", [("limb:2:+20%", [1.4, 1.68, 0.8]), ("limb:shoulder:-20%", [1.12, 1.4, 0.8]),
                                           ("limb:3:x1.5", [1.4, 1.4, 1.2]), ("tool:0.3", [1.4, 1.4, 1.1])])
def test_a_changed_limb_or_tool_moves_the_hand_where_the_longer_arm_has_it(tmp_path, change, limbs):
    path = write_changed_arm(PAPER, [change], tmp_path / "changed.xml")
    postures = np.random.default_rng(0).uniform([-60, 0, -10], [150, 150, 150], size=(20, 3))
    np.testing.assert_allclose(_hands(path, postures), _planar_hand(postures, np.array(limbs)), atol=1e-12)
    np.testing.assert_allclose(ArmSpec.from_mjcf(path).limb_lengths, limbs, atol=1e-12)
    np.testing.assert_allclose(ArmSpec.from_mjcf(path).ranges_deg, ArmSpec.from_mjcf(PAPER).ranges_deg, atol=1e-9)


def test_a_range_change_narrows_the_joint_and_its_servo_about_the_centre(tmp_path):
    path = write_changed_arm(PAPER, ["range:elbow:0.5"], tmp_path / "changed.xml")
    m = mujoco.MjModel.from_xml_path(str(path))
    np.testing.assert_allclose(np.degrees(m.jnt_range[1]), [37.5, 112.5], atol=1e-9)
    np.testing.assert_allclose(np.degrees(m.actuator_ctrlrange[1]), [37.5, 112.5], atol=1e-9)
    np.testing.assert_allclose(np.degrees(m.jnt_range[[0, 2]]), [[-60, 150], [-10, 150]], atol=1e-9)
    explicit = tmp_path / "explicit.xml"  # a servo with its own control range (radians), none inherited
    explicit.write_text(PAPER.read_text().replace('<position kp="6400" inheritrange="1"/>', '<position kp="6400"/>')
                        .replace('<position name="elbow" joint="elbow" class="elbow"/>',
                                 '<position name="elbow" joint="elbow" class="elbow" '
                                 'ctrlrange="0 2.6179938779914944"/>'))
    m = mujoco.MjModel.from_xml_path(str(write_changed_arm(explicit, ["range:elbow:0.5"], tmp_path / "c2.xml")))
    np.testing.assert_allclose(np.degrees(m.actuator_ctrlrange[1]), [37.5, 112.5], atol=1e-9)
    physics = load_physics(path)  # the plant keeps the arm inside the new range
    physics.set_posture([0, 111.5, 0])
    physics.move(np.array([0, 1.8, 0]), "kinematic")
    assert physics.posture()[1] == pytest.approx(112.5)


def test_a_3d_arm_changes_too_and_its_includes_still_resolve(tmp_path):
    path = write_changed_arm(ARM4, ["limb:elbow:+20%", "tool:0.05"], tmp_path / "sub" / "changed.xml")
    spec = ArmSpec.from_mjcf(path)
    np.testing.assert_allclose(spec.limb_lengths, [0.0, 0.30, 0.324, 0.14], atol=1e-12)
    assert spec.joint_names == ArmSpec.from_mjcf(ARM4).joint_names and spec.hand_dims == 3


@pytest.mark.parametrize("text, message", [
    ("elbow:+20%", "unknown kind"), ("limb:2", "limb:LIMB:AMOUNT"), ("limb:2:20", r"\+P% or -P%"),
    ("limb:2:+95%x", r"\+P% or -P%"), ("limb:2:-95%", "outside"), ("tool:-1", "> 0"), ("tool:nan", "finite"),
    ("tool:a", "must be a number"), ("range:elbow:1.5", r"\(0, 1\]"), ("range:elbow", "range:JOINT:FACTOR")])
def test_bad_change_texts_are_refused_by_name(text, message):
    with pytest.raises(ValueError, match=message):
        parse_change(text)


@pytest.mark.parametrize("change, message", [("limb:knee:+20%", "neither a joint"), ("limb:4:+20%", "1..3"),
                                             ("range:knee:0.5", "neither a joint")])
def test_changes_of_joints_the_arm_lacks_are_refused(tmp_path, change, message):
    with pytest.raises(ValueError, match=message):
        write_changed_arm(PAPER, [change], tmp_path / "c.xml")
    with pytest.raises(ValueError, match="length 0"):  # the 4-DOF arm's yaw and shoulder share one place
        write_changed_arm(ARM4, ["limb:yaw:+20%"], tmp_path / "c.xml")


# --------------------------------------------------------------------------------------------------
# the carried-over model


def test_a_model_carried_to_a_narrower_range_keeps_its_frame_and_its_file_says_so(base, tmp_path):
    path = write_changed_arm(PAPER, ["range:elbow:0.5"], tmp_path / "changed.xml")
    physics = load_physics(path)
    carried = base.for_changed_body(physics, {"change": "range:elbow:0.5"})
    assert carried.arm_record[CONTEXT_RANGES_KEY] == base.arm_record["ranges_deg"]
    assert carried.arm_record["ranges_deg"][1] == pytest.approx([37.5, 112.5])
    posture = np.array([30.0, 60.0, 40.0])
    for a, b in zip(base.local_models(posture).values(), carried.local_models(posture).values()):
        np.testing.assert_array_equal(a, b)  # the same classifiers match: the frame is the original one
    carried.save(tmp_path / "m.npz")
    loaded = ArmForwardModel.load(tmp_path / "m.npz")
    np.testing.assert_array_equal(loaded.context([posture]), base.context([posture]))
    loaded.check_arm(physics.spec)
    with pytest.raises(ValueError, match="train a model on this arm"):
        base.check_arm(physics.spec)
    wider = tmp_path / "wider.xml"  # a body whose elbow turns further than the model's frame
    wider.write_text(PAPER.read_text().replace('range="0 150"', 'range="0 170"'))
    with pytest.raises(ValueError, match="widen"):
        loaded.for_changed_body(load_physics(wider))
    # babbling samples of the changed body reach XCSF in the model's frame (training._model_context)
    rng = np.random.default_rng(3)
    ctx, change, hand = sample_training_data(500, 0.1, np.random.default_rng(3), plant=Plant("kinematic", physics))
    postures = denormalise_posture(ctx, physics.joint_ranges_deg())
    by_hand = np.mean(np.abs(carried.predict_hand_change(postures, change) - hand))
    assert training.prediction_error(carried, 500, rng) == pytest.approx(by_hand, rel=1e-9)


def test_learn_scales_movements_as_training_scales_its_samples(base):
    rng = np.random.default_rng(1)
    postures = rng.uniform([0, 20, 10], [100, 120, 120], size=(50, 3))
    change = rng.uniform(-0.18, 0.18, size=(50, 3))
    hand = hand_positions(postures + change) - hand_positions(postures)
    one, two = (ArmForwardModel(_copy(base.xcsf), base.joint_scale_deg, base.info, base.arm_record)
                for _ in range(2))
    errors = one.learn(postures, change, hand)
    two.xcsf.partial_fit(change / two.joint_scale_deg, hand, context=normalise_posture(postures,
                                                                                       paper_arm.JOINT_RANGES_DEG))
    np.testing.assert_array_equal(errors, two.xcsf.train_errors_)
    np.testing.assert_array_equal(one.xcsf.classifiers()["weights"], two.xcsf.classifiers()["weights"])
    with pytest.raises(ValueError, match="hand changes"):
        one.learn(postures, change, hand[:, :1])


def _copy(est):
    import copy

    return copy.deepcopy(est)


def test_set_learning_params_changes_how_a_fitted_model_learns(base):
    est = _copy(base.xcsf)
    set_learning_params(est, rls_lambda=0.99, theta_ga=1e12)
    assert est.params_.rls_lambda == 0.99 and est.params_.theta_ga == 1e12
    with pytest.raises(ValueError, match="changes only"):
        set_learning_params(est, n_max=10)
    with pytest.raises(ValueError):
        set_learning_params(est, rls_lambda=-1.0)
    assert est.rls_lambda == 0.99 and est.params_.rls_lambda == 0.99  # left as it was


# --------------------------------------------------------------------------------------------------
# learning while acting


class _Recorder:
    joint_scale_deg = 0.18

    def __init__(self):
        self.calls = []

    def learn(self, p, u, h):
        self.calls.append((p, u, h))
        return np.zeros(len(p))


def test_each_movement_is_learned_at_its_midpoint_scaled_to_the_training_size():
    rec = _Recorder()
    learner = adapt.MovementLearner(rec, n_steps=100, learn_every=2)
    a = {"posture": np.array([10.0, 20.0, 30.0]), "hand": np.array([1.0, 2.0])}
    b = {"posture": np.array([11.8, 20.0, 29.1]), "hand": np.array([1.1, 2.3])}
    learner.observe(a, b)
    learner.observe(b, b)  # no movement: nothing learned, not counted
    assert learner.steps == 1 and not rec.calls
    learner.observe(b, a)
    (p, u, h), = rec.calls
    np.testing.assert_allclose(p[0], [10.9, 20.0, 29.55])
    np.testing.assert_allclose(u[0], [0.18, 0.0, -0.09])
    np.testing.assert_allclose(h[0], [0.01, 0.03])
    np.testing.assert_allclose(u[1], -u[0])


def test_learning_while_acting_changes_the_model_and_lowers_its_error_on_the_new_body(base, tmp_path):
    path = write_changed_arm(PAPER, ["tool:1.0"], tmp_path / "changed.xml")
    physics = load_physics(path)
    model = base.for_changed_body(physics)
    set_learning_params(model.xcsf, theta_ga=1e12)
    tests = reaching.level_tests(0.3, physics)
    before = training.prediction_error(model, 1000, np.random.default_rng(7))
    weights = model.xcsf.classifiers()["weights"].copy()
    seen = []
    run = adapt.act_and_learn(model, physics, tests, 3000, np.random.default_rng(0), noise_deg=0.5, learn_every=10,
                              every=1000, on_step=lambda m, k: seen.append(k), radius=0.05)
    after = training.prediction_error(model, 1000, np.random.default_rng(7))
    assert run["steps"] == 3000 and seen == [1000, 2000, 3000] and run["online_errors"].size == 3000
    assert not np.array_equal(weights, model.xcsf.classifiers()["weights"])
    assert after < 0.8 * before
    e = adapt.evaluate(model, tests, path, radius=0.05)
    assert e["n_tests"] == 78 and e["success_rate"] >= 0.95


def test_a_fresh_model_babbles_until_it_has_classifiers_and_stalls_without_noise(tmp_path):
    path = write_changed_arm(PAPER, ["limb:2:-20%"], tmp_path / "changed.xml")
    fresh = training.make_arm_model(0, arm=path, eps0=1e-4, n_max=1600)
    tests = reaching.level_tests(0.3, path)[:5]
    assert adapt.evaluate(fresh, tests, path)["outcomes"]["no_model"] == 5
    run = adapt.act_and_learn(fresh, path, tests, 300, np.random.default_rng(0), noise_deg=0.5, radius=0.05)
    assert run["steps"] == 300 and fresh.n_macro > 0
    with pytest.raises(ValueError, match="no movement"):
        adapt.act_and_learn(training.make_arm_model(0, arm=path, n_max=1600), path, tests, 10,
                            np.random.default_rng(0), noise_deg=0.0)


def test_the_papers_suite_is_the_level_suite_of_its_arm():
    for a, b in zip(reaching.suite_tests(0.3), reaching.level_tests(0.3)):
        np.testing.assert_array_equal(a.start, b.start)
        np.testing.assert_array_equal(a.goal, b.goal)


def test_the_adapt_command_writes_curves_and_refuses_bad_changes(base, tmp_path, capsys):
    base.save(tmp_path / "base.npz")
    out = tmp_path / "run"
    assert main(["adapt", "--change", "limb:2:+20%", "--model", str(tmp_path / "base.npz"), "--seeds", "1",
                 "--steps", "200", "--eval-every", "100", "--no-progress",
                 "--conditions", "learning", "frozen", "scratch_babbling", "--out", str(out)]) == 0
    result = json.loads((out / "adapt.json").read_text())
    assert result["aggregate"]["learning"]["steps"] == [0, 100, 200]
    assert (out / "adapt.png").stat().st_size > 10_000 and ArmSpec.from_mjcf(out / "changed_arm.xml")
    assert ArmForwardModel.load(out / "adapted_seed0.npz").info["adapted"]["from"]["file"] == "planar_arm.xml"
    assert "learning" in capsys.readouterr().out
    assert main(["adapt", "--change", "limb:2:+20", "--out", str(out)]) == 2
    assert "+P% or -P%" in capsys.readouterr().err


def test_the_arm_practises_on_the_suite_or_on_random_tests_of_the_changed_body(tmp_path):
    from tasks.experiments import adapt_runs

    path = write_changed_arm(PAPER, ["tool:0.3"], tmp_path / "changed.xml")
    suite = adapt_runs.changed_suite(None, path, 0.3)
    paper = reaching.suite_tests(0.3)
    assert len(suite) == 78 and all(np.allclose(a.start, b.start, rtol=0, atol=1e-9) for a, b in zip(suite, paper))
    np.testing.assert_allclose(suite[0].goal, _planar_hand(suite[0].goal_posture, np.array([1.4, 1.4, 1.1])),
                               atol=1e-12)
    assert adapt_runs.practice_tests("suite", suite, path, 0.3, 0) is suite
    practice = adapt_runs.practice_tests("random", suite, path, 0.3, 0)
    assert len(practice) == adapt_runs.PRACTICE_SIZE
    postures = np.array([t.goal_posture for t in practice])
    np.testing.assert_allclose([t.goal for t in practice], _hands(path, postures), atol=1e-12)
    with pytest.raises(ValueError, match="act_on"):
        adapt_runs.adapt_experiment(["tool:0.3"], tmp_path / "x", act_on="elsewhere")


def test_a_given_model_must_be_of_the_arm_that_changes(base, tmp_path):
    from tasks.experiments import adapt_runs

    base.save(tmp_path / "paper.npz")
    with pytest.raises(ValueError, match="train a model on this arm"):
        adapt_runs.adapt_experiment(["limb:elbow:+20%"], tmp_path / "x", seeds=[0], arm=ARM4,
                                    base_model=tmp_path / "paper.npz", steps=10)
