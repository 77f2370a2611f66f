"""Forward-model learning of the arm (tasks.forward_model): it learns, units, files, seeding."""

import json
import math

import numpy as np
import pytest

from tasks import paper_arm
from tasks.babbling import sample_training_data
from tasks.learned.base import JOINT_SCALE_DEG
from tasks.learned.forward import ArmForwardModel
from tasks.learned.record import ModelLoadError, sidecar_path
from tasks.postures import normalise_posture
from tasks.training import continue_training, make_arm_model, prediction_error, sample_rng, train_arm_model
from xcsf import XCSF

# postures well inside the train border 0.1 (degrees)
POSTURES = np.array([[0.0, 50.0, 50.0], [45.0, 75.0, 70.0], [100.0, 30.0, 100.0], [-20.0, 120.0, 20.0],
                     [60.0, 100.0, 120.0]])


@pytest.fixture(scope="module")
def model30k():
    return train_arm_model(30_000, seed=0, train_border=0.1)


def _cosines(a, b):
    return np.sum(a * b, axis=0) / (np.linalg.norm(a, axis=0) * np.linalg.norm(b, axis=0))


def test_model_learns_to_predict_hand_changes(model30k):
    rng = np.random.default_rng(123)
    err = prediction_error(model30k, 4000, rng, train_border=0.1)
    _, _, hand = sample_training_data(4000, 0.1, np.random.default_rng(123))
    zero_err = float(np.mean(np.abs(hand)))  # the error of predicting no change
    assert err < 0.2 * zero_err, (err, zero_err)
    assert model30k.n_iter == 30_000
    assert 0 < model30k.n_micro <= 6400


def test_learned_jacobians_point_like_the_true_ones(model30k):
    for p in POSTURES:
        J, num, fit = model30k.jacobians(p)
        assert J.shape[1:] == (2, 3) and J.shape[0] == num.shape[0] == fit.shape[0] > 0
        true = paper_arm.analytic_jacobian(p)
        for w in (fit, num):
            mean = np.tensordot(w / w.sum(), J, axes=1)
            cos = _cosines(mean, true)
            assert np.all(cos > 0.9), (p, cos)
        # and magnitudes per radian, not per degree or per 0.18 degrees
        mean = np.tensordot(fit / fit.sum(), J, axes=1)
        ratio = np.linalg.norm(mean, axis=0) / np.linalg.norm(true, axis=0)
        assert np.all((ratio > 0.7) & (ratio < 1.3)), (p, ratio)


def test_jacobians_unit_conversion_from_exactly_linear_data():
    posture = np.array([30.0, 60.0, 90.0])
    J_true = paper_arm.analytic_jacobian(posture)  # per radian
    rng = np.random.default_rng(0)
    n = 3000
    u_deg = rng.uniform(-JOINT_SCALE_DEG, JOINT_SCALE_DEG, size=(n, 3))
    hand = np.radians(u_deg) @ J_true.T
    ctx = np.repeat(normalise_posture(posture, paper_arm.JOINT_RANGES_DEG)[None], n, axis=0)
    est = XCSF(n_max=50, eps0=1e-6, random_state=1)
    est.fit(u_deg / JOINT_SCALE_DEG, hand, context=ctx)
    model = ArmForwardModel(est)
    J, num, fit = model.jacobians(posture)
    assert J.shape[0] >= 1
    assert np.allclose(J, J_true[None], rtol=1e-5, atol=1e-6), np.abs(J - J_true).max()
    assert np.allclose(model.predict_hand_change(posture, [[0.1, -0.05, 0.02]]),
                       np.radians([0.1, -0.05, 0.02]) @ J_true.T, atol=1e-9)

    # weights set by hand: W[:, :, 1:] is hand change per 0.18 degrees; column 0 (offset) is ignored
    pop = est.population_
    rows = est.match_set(ctx[:1])
    W = np.arange(6, dtype=float).reshape(2, 3) * 1e-3
    pop.weights[rows, :, 0] = 123.0
    pop.weights[rows, :, 1:] = W
    J, _, _ = model.jacobians(posture)
    assert np.allclose(J, W / math.radians(0.18))


def test_save_load_roundtrip_keeps_scale_and_model(tmp_path):
    model = train_arm_model(2000, seed=3)
    path = tmp_path / "m.npz"
    model.save(path)
    assert not sidecar_path(path).exists()  # one file
    back = ArmForwardModel.load(path)
    assert back.joint_scale_deg == JOINT_SCALE_DEG
    assert back.n_iter == 2000 and back.info["seed"] == 3
    for p in POSTURES:
        for a, b in zip(model.jacobians(p), back.jacobians(p)):
            np.testing.assert_array_equal(a, b)


def test_load_refuses_bad_files_with_clear_errors(tmp_path):
    model = train_arm_model(500, seed=1)
    good = tmp_path / "good.npz"
    model.save(good)
    with pytest.raises(ModelLoadError, match="does not exist"):
        ArmForwardModel.load(tmp_path / "missing.npz")
    with pytest.raises(ModelLoadError, match="is a folder"):
        ArmForwardModel.load(tmp_path)
    # an XCSF file without the arm record and without a sidecar
    bare = tmp_path / "bare.npz"
    model.xcsf.save(bare)
    with pytest.raises(ModelLoadError, match="sidecar"):
        ArmForwardModel.load(bare)
    # corrupt model file
    bad = tmp_path / "bad.npz"
    bad.write_bytes(b"not a zip at all")
    with pytest.raises(ModelLoadError):
        ArmForwardModel.load(bad)
    # truncated model file
    trunc = tmp_path / "trunc.npz"
    trunc.write_bytes(good.read_bytes()[:200])
    with pytest.raises(ModelLoadError):
        ArmForwardModel.load(trunc)
    # corrupt and wrong sidecars of a two-file model
    sidecar_path(bare).write_text("{not json")
    with pytest.raises(ModelLoadError, match="JSON"):
        ArmForwardModel.load(bare)
    meta = {"format": "xcsf-arm-forward-model", "version": 1, "joint_scale_deg": -1}
    sidecar_path(bare).write_text(json.dumps(meta))
    with pytest.raises(ModelLoadError, match="joint_scale_deg"):
        ArmForwardModel.load(bare)
    sidecar_path(bare).write_text(json.dumps({**meta, "joint_scale_deg": 1e-300}))
    with pytest.raises(ModelLoadError, match="joint_scale_deg"):
        ArmForwardModel.load(bare)
    sidecar_path(bare).write_text(json.dumps({**meta, "joint_scale_deg": 0.18, "version": 99}))
    with pytest.raises(ModelLoadError, match="version"):
        ArmForwardModel.load(bare)


def test_seeding_and_chunking_do_not_change_the_run():
    a = train_arm_model(3000, seed=5)
    seen = []
    b = train_arm_model(3000, seed=5, callback=lambda m, it, e: seen.append((it, len(e))), callback_every=1000)
    c = make_arm_model(5)
    rng = sample_rng(5)
    continue_training(c, 2000, rng)
    continue_training(c, 1000, rng)
    assert seen == [(1000, 1000), (2000, 1000), (3000, 1000)]
    for other in (b, c):
        np.testing.assert_array_equal(a.xcsf.population_.weights, other.xcsf.population_.weights)
    d = train_arm_model(3000, seed=6)
    assert not np.array_equal(a.xcsf.population_.weights, d.xcsf.population_.weights)


def test_callback_errors_are_online_errors():
    errors = []
    train_arm_model(4000, seed=2, callback=lambda m, it, e: errors.append(float(np.mean(e))), callback_every=2000)
    assert len(errors) == 2 and all(np.isfinite(errors))
    assert errors[1] < errors[0]  # learning


def test_bad_arguments():
    with pytest.raises(ValueError, match="n_iter"):
        train_arm_model(-1, seed=0)
    with pytest.raises(ValueError, match="train_border"):
        train_arm_model(10, seed=0, train_border=0.5)
    with pytest.raises(ValueError, match="seed"):
        train_arm_model(10, seed=-2)
    with pytest.raises(ValueError, match="plant_mode"):
        train_arm_model(10, seed=0, plant_mode="wobbly")
    with pytest.raises(ValueError):
        ArmForwardModel(XCSF(), joint_scale_deg=0)


def test_dynamic_plant_trains():
    model = train_arm_model(200, seed=0, plant_mode="dynamic")
    assert model.n_iter == 200 and model.n_macro > 0


def test_jacobians_batch_equals_jacobians_per_posture(model30k):
    rng = np.random.default_rng(8)
    postures = rng.uniform(paper_arm.JOINT_RANGES_DEG[:, 0], paper_arm.JOINT_RANGES_DEG[:, 1], (25, 3))
    J, num, fit, offsets = model30k.jacobians_batch(postures)
    assert offsets[0] == 0 and offsets[-1] == len(J) == len(num) == len(fit)
    for r, p in enumerate(postures):
        sl = slice(offsets[r], offsets[r + 1])
        for a, b in zip((J[sl], num[sl], fit[sl]), model30k.jacobians(p)):
            assert np.array_equal(a, b)
    lm = model30k.xcsf.local_models_batch(normalise_posture(postures, paper_arm.JOINT_RANGES_DEG))
    assert np.array_equal(lm["offsets"], offsets)
    with pytest.raises(ValueError, match="shoulder"):
        model30k.jacobians_batch([[500.0, 0.0, 0.0]])
    with pytest.raises(ValueError, match=r"\(k, 3\)"):
        model30k.jacobians_batch([10.0, 20.0, 30.0])
    with pytest.raises(ValueError, match="NaN"):
        model30k.xcsf.local_models_batch([[np.nan, 0.5, 0.5]])
