"""The direct inverse model (tasks.inverse_model) and the method inverse-xcsf: it learns the local
pseudo-inverse, reaches, its file says what it is, and bad input is refused by name.

One model for the module: the paper's arm, 20k iterations, N = 1600 (about 7 s; the kernel shape
k=3, p=3, 3 outputs is the one new compile of these tests)."""

from pathlib import Path

import numpy as np
import pytest

from control.direct_inverse import LocalInverse
from tasks import paper_arm, reaching
from tasks.babbling import sample_training_data
from tasks.closed_loop import run_suite
from tasks.learned.forward import ArmForwardModel
from tasks.learned.inverse import ArmInverseModel, direction_context, hand_scale_of
from tasks.learned.loader import load_model
from tasks.learned.record import ModelLoadError
from tasks.training import make_arm_model, prediction_error, train_arm_model

FIXTURES = Path(__file__).resolve().parents[1] / "fixtures"
POSTURES = np.array([[0.0, 50.0, 50.0], [45.0, 75.0, 70.0], [100.0, 30.0, 100.0], [-20.0, 120.0, 20.0],
                     [60.0, 100.0, 120.0]])
DIRECTIONS = np.stack([np.cos(np.linspace(0, 2 * np.pi, 16, endpoint=False)),
                       np.sin(np.linspace(0, 2 * np.pi, 16, endpoint=False))])


@pytest.fixture(scope="module")
def inverse20k():
    return train_arm_model(20_000, seed=0, n_max=1600, inverse=True)


@pytest.fixture(scope="module")
def forward_file(tmp_path_factory):
    path = tmp_path_factory.mktemp("fwd") / "forward.npz"
    ArmForwardModel.load(FIXTURES / "arm_two_file_v1.npz").save(path)   # a forward model, current layout
    return path


def test_learned_local_inverse_is_the_pseudo_inverse_of_the_true_jacobian(inverse20k):
    # On one-joint-at-a-time babbling (isotropic joint changes) least squares of dq on dx gives J^+.
    # What the loop needs of the mean map B: J B d points along d (the hand moves toward the goal),
    # at a gain near 1. Measured at these postures (20k iterations, N 1600): the worst cosine over 16
    # directions 0.69..0.997 (mean over all 0.93), trace(J B)/2 0.55..0.75 (RLS on noisy targets
    # shrinks the maps a little; the command is rescaled, so only a units error of 57x or 0.18x
    # matters). Bounds: worst cosine 0.5 per posture, mean 0.85, gain in [0.3, 1.3].
    controller = LocalInverse(joint_ranges_deg=paper_arm.JOINT_RANGES_DEG)
    cosines = []
    for p in POSTURES:
        B = controller.mean_map(*inverse20k.inverse_maps(p))
        JB = paper_arm.analytic_jacobian(p) @ B
        V = JB @ DIRECTIONS
        c = np.sum(V * DIRECTIONS, axis=0) / np.linalg.norm(V, axis=0)
        assert c.min() > 0.5, (p, c.min())
        assert 0.3 < np.trace(JB) / 2 < 1.3, (p, JB)
        cosines.append(c)
    assert np.mean(cosines) > 0.85


def test_inverse_error_is_near_the_babbling_noise_floor(inverse20k):
    # the null-space part of each babbled joint change cannot be predicted (0.144 on this arm, see
    # INVERSE_EPS0); what predicting no joint change at all scores: 0.33
    err = prediction_error(inverse20k, 3000, np.random.default_rng(7))
    assert 0.14 < err < 0.2, err


def test_inverse_xcsf_reaches_easy_tests(inverse20k):
    tests = reaching.suite_tests(0.3)[::13]   # 6 of the 78
    summary, records = run_suite(inverse20k, "inverse-xcsf", tests)
    assert summary["n_success"] == len(tests), [r["outcome"] for r in records]
    assert summary["mean_path_efficiency"] > 0.8


def test_file_round_trip_and_kinds_refused_by_name(inverse20k, forward_file, tmp_path):
    path = tmp_path / "inverse.npz"
    inverse20k.save(path)
    back = load_model(path)
    assert isinstance(back, ArmInverseModel) and back.hand_scale == inverse20k.hand_scale
    for p in POSTURES[:2]:
        for a, b in zip(back.inverse_maps(p), inverse20k.inverse_maps(p)):
            np.testing.assert_array_equal(a, b)
    with pytest.raises(ModelLoadError, match="is an inverse model.*inverse-xcsf"):
        ArmForwardModel.load(path)
    with pytest.raises(ModelLoadError, match="is a forward model.*train --inverse"):
        ArmInverseModel.load(forward_file)
    with pytest.raises(ModelLoadError, match="is a forward model"):
        load_model(forward_file, "inverse")
    assert isinstance(load_model(forward_file), ArmForwardModel)
    forward = ArmForwardModel.load(forward_file)
    with pytest.raises(ValueError, match="inverse-xcsf.*the model is a forward model.*needs an inverse model"):
        run_suite(forward, "inverse-xcsf", reaching.suite_tests(0.3)[:1])
    with pytest.raises(ValueError, match="pinv.*the model is an inverse model"):
        run_suite(inverse20k, "pinv", reaching.suite_tests(0.3)[:1])


def test_bad_input_is_refused_by_name(inverse20k):
    with pytest.raises(ValueError, match="NaN"):
        inverse20k.inverse_maps([np.nan, 50.0, 50.0])
    with pytest.raises(ValueError, match="3 joint angles"):
        inverse20k.inverse_maps([10.0, 50.0])
    with pytest.raises(ValueError, match="elbow.*outside"):
        inverse20k.inverse_maps([10.0, 170.0, 50.0])
    with pytest.raises(ValueError, match="hand_change must hold 2"):
        inverse20k.predict_joint_change(POSTURES[:2], np.zeros((2, 3)))
    with pytest.raises(ValueError, match="hand_change contains NaN"):
        inverse20k.predict_joint_change(POSTURES[:1], [[np.nan, 0.0]])
    with pytest.raises(ValueError, match="hand_scale"):
        ArmInverseModel(inverse20k.xcsf, hand_scale=0.0)


def test_untrained_inverse_model_is_set_up_for_its_arm():
    m = make_arm_model(0, inverse=True)
    assert isinstance(m, ArmInverseModel) and m.info["eps0"] == 0.15 and m.info["inverse"]
    assert m.hand_scale == pytest.approx(hand_scale_of(3.6)) == pytest.approx(np.radians(0.18) * 3.6)
    ctx, change, hand = sample_training_data(4, 0.1, np.random.default_rng(0))
    x, y, context = m.training_sample(ctx, change, hand)
    np.testing.assert_array_equal(x, hand / m.hand_scale)
    np.testing.assert_array_equal(y, change / 0.18)
    assert context is ctx


def test_direction_context_conditions_on_the_hand_change_direction():
    # (no training: the k = 5 kernels of this mode would be a second compile; the mode's numbers
    # come from tasks.experiments.inverse_compare --contexts)
    m = make_arm_model(0, inverse=True, inverse_context="posture+direction")
    ctx, change, hand = sample_training_data(4, 0.1, np.random.default_rng(0))
    x, y, context = m.training_sample(ctx, change, hand)
    unit = hand / np.linalg.norm(hand, axis=1, keepdims=True)
    np.testing.assert_array_equal(context[:, :3], ctx)
    np.testing.assert_allclose(context[:, 3:], (unit + 1) / 2)
    np.testing.assert_array_equal(direction_context(np.zeros((1, 2))), [[0.5, 0.5]])
    with pytest.raises(ValueError, match="give direction=goal - hand"):
        m.inverse_maps(POSTURES[0])
    with pytest.raises(ValueError, match=r"direction must have shape \(2,\)"):
        m.inverse_maps(POSTURES[0], [1.0, 0.0, 0.0])
    with pytest.raises(ValueError, match="inverse_context"):
        make_arm_model(0, inverse_context="posture+direction")


def test_commands_train_an_inverse_model_and_refuse_the_wrong_kind(inverse20k, forward_file, tmp_path, capsys):
    from tasks.cli.main import main

    model = tmp_path / "inv.npz"
    assert main(["train", "--inverse", "--iterations", "1000", "--no-progress", "--out", str(model)]) == 0
    out = capsys.readouterr().out
    assert "joint-change error" in out and isinstance(load_model(model), ArmInverseModel)
    inverse20k.save(model)
    tests = tmp_path / "tests.json"
    tests.write_text('[{"start": [30, 60, 60], "goal": [1.5, 3.0]}]')
    assert main(["reach", "--model", str(model), "--method", "inverse-xcsf", "--tests", str(tests),
                 "--out", str(tmp_path / "r.json")]) == 0
    assert "reached=1" in capsys.readouterr().out
    for argv, words in (
            (["reach", "--model", str(model), "--method", "pinv", "--out", str(tmp_path / "r.json")],
             "is an inverse model"),
            (["reach", "--model", str(forward_file), "--method", "inverse-xcsf", "--out", str(tmp_path / "r.json")],
             "is a forward model"),
            (["train", "--inverse-context", "posture", "--iterations", "10", "--out", str(tmp_path / "x.npz")],
             "--inverse-context needs --inverse")):
        assert main(argv) == 2
        err = capsys.readouterr().err
        assert words in err and err.count("\n") == 1, err


def test_forward_model_runs_refuse_inverse_xcsf(tmp_path, capsys):
    from tasks.cli.experiments import main

    assert main(["figure56", "--methods", "inverse-xcsf", "--runs", "1", "--out", str(tmp_path / "f")]) == 2
    assert "needs an inverse model" in capsys.readouterr().err


def test_an_interrupted_inverse_training_resumes_bit_for_bit(tmp_path):
    ckpt = tmp_path / "inv.ckpt"

    def crash_at_3000(model, iteration, errors):
        if iteration == 3000:
            raise KeyboardInterrupt  # after the checkpoint of iteration 2000

    kwargs = dict(n_iter=4000, seed=1, n_max=400, inverse=True, checkpoint=ckpt, checkpoint_every=2000,
                  callback_every=1000)
    with pytest.raises(KeyboardInterrupt):
        train_arm_model(**kwargs, callback=crash_at_3000)
    resumed_at = []
    resumed = train_arm_model(**kwargs, callback=lambda *a: None, resume=True, on_resume=resumed_at.append)
    whole = train_arm_model(4000, seed=1, n_max=400, inverse=True)
    assert resumed_at == [2000] and isinstance(resumed, ArmInverseModel)
    assert resumed.hand_scale == whole.hand_scale and resumed.context == whole.context
    for a, b in zip(resumed.xcsf.population_, whole.xcsf.population_):
        np.testing.assert_array_equal(a, b)
