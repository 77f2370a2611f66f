"""The arm's model is one file (issue 15, item 1): the arm record rides in the XCSF model file's
metadata under its digest; two-file models of the earlier layout still load, and a sidecar of
another run is refused by name."""

import json
import shutil
import threading
import zipfile
from pathlib import Path

import numpy as np
import pytest

from tasks.learned.forward import ArmForwardModel
from tasks.learned.record import ModelLoadError, sidecar_path
from tasks.training import train_arm_model
from xcsf import XCSF, ModelFileError
from xcsf.io import read_model_file

FIXTURES = Path(__file__).resolve().parents[1] / "fixtures"
LEGACY = FIXTURES / "arm_two_file_v1.npz"


@pytest.fixture(scope="module")
def models():
    return train_arm_model(1200, seed=1, n_max=80), train_arm_model(1500, seed=2, n_max=80)


def _legacy_copy(tmp_path, name="old.npz"):
    dest = tmp_path / name
    shutil.copy(LEGACY, dest)
    shutil.copy(sidecar_path(LEGACY), sidecar_path(dest))
    return dest


def test_a_model_is_one_file_with_its_record_under_the_digest(tmp_path, models):
    a, _ = models
    path = tmp_path / "m.npz"
    a.save(path)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["m.npz"]
    header = read_model_file(path).header
    assert "digest" in header
    record = header["metadata"]["arm"]
    assert record["n_iter"] == 1200 and record["info"]["seed"] == 1
    assert record["joint_scale_deg"] == a.joint_scale_deg
    back = ArmForwardModel.load(path)
    assert back.info == a.info and back.n_iter == a.n_iter
    rng = np.random.default_rng(0)
    postures = rng.uniform([-40, 20, 10], [130, 130, 130], size=(50, 3))
    changes = rng.uniform(-0.18, 0.18, size=(50, 3))
    np.testing.assert_array_equal(back.predict_hand_change(postures, changes),
                                  a.predict_hand_change(postures, changes))


def _rewrite_header(path, edit):
    """Edits the JSON header of a model file in place (the arrays untouched)."""
    with np.load(path) as z:
        data = {k: z[k] for k in z.files}
    header = json.loads(data["header"].tobytes())
    edit(header)
    data["header"] = np.frombuffer(json.dumps(header).encode(), np.uint8)
    np.savez(path, **data)


def test_an_edited_record_or_array_is_refused_by_the_digest(tmp_path, models):
    a, _ = models
    path = tmp_path / "m.npz"
    a.save(path)
    _rewrite_header(path, lambda h: h["metadata"]["arm"].__setitem__("joint_scale_deg", 1e-300))
    with pytest.raises(ModelLoadError, match="digest"):
        ArmForwardModel.load(path)
    a.save(path)
    with np.load(path) as z:
        data = {k: z[k] for k in z.files}
    data["pop_weights"] = data["pop_weights"] + 1e-12
    np.savez(path, **data)
    with pytest.raises(ModelFileError, match="digest"):
        XCSF.load(path)


def test_two_file_models_of_the_earlier_layout_load_with_the_same_predictions(tmp_path):
    expected = np.load(FIXTURES / "arm_two_file_v1_expected.npz")
    model = ArmForwardModel.load(_legacy_copy(tmp_path))
    assert model.n_iter == 1500 and model.info["seed"] == 4
    np.testing.assert_array_equal(model.predict_hand_change(expected["postures"], expected["changes"]),
                                  expected["predictions"])
    # saving it again gives one file; the sidecar of the replaced model goes
    again = tmp_path / "old.npz"
    model.save(again)
    assert not sidecar_path(again).exists()
    np.testing.assert_array_equal(ArmForwardModel.load(again).predict_hand_change(
        expected["postures"], expected["changes"]), expected["predictions"])


def test_a_sidecar_of_another_run_is_refused_by_name(tmp_path, models):
    a, b = models
    path = tmp_path / "mixed.npz"
    a.xcsf.save(path)  # model of run a, two-file layout
    side = sidecar_path(path)
    side.write_text(json.dumps({"format": "xcsf-arm-forward-model", "version": 1, "joint_scale_deg": 0.18,
                                "n_iter": b.n_iter, "info": b.info}))
    with pytest.raises(ModelLoadError, match=r"does not belong.*1500 iterations, the model holds 1200"):
        ArmForwardModel.load(path)
    side.write_text(json.dumps({"format": "xcsf-arm-forward-model", "version": 1, "joint_scale_deg": 0.18,
                                "n_iter": a.n_iter, "info": {**a.info, "n_max": 6400}}))
    with pytest.raises(ModelLoadError, match=r"does not belong.*n_max=6400"):
        ArmForwardModel.load(path)
    side.write_text('{"format": "xcsf-arm-forward-model", "format": "x", "version": 1}')
    with pytest.raises(ModelLoadError, match="duplicate key 'format'"):
        ArmForwardModel.load(path)


def test_a_model_name_ending_in_the_sidecar_suffix_is_refused(tmp_path, models):
    with pytest.raises(ValueError, match=r"\.arm\.json"):
        models[0].save(tmp_path / "other.npz.arm.json")
    assert not list(tmp_path.iterdir())


def test_concurrent_writers_to_one_path_leave_one_whole_model_of_one_run(tmp_path, models):
    path = tmp_path / "m.npz"
    errors = []

    def write(model):
        try:
            for _ in range(8):
                model.save(path)
        except BaseException as e:  # noqa: BLE001 - reported below
            errors.append(e)

    threads = [threading.Thread(target=write, args=(m,)) for m in models]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert not errors
    back = ArmForwardModel.load(path)
    src = {m.n_iter: m for m in models}[back.n_iter]
    assert back.info == src.info
    np.testing.assert_array_equal(back.xcsf.population_.weights, src.xcsf.population_.weights)
    assert [p.name for p in tmp_path.iterdir()] == ["m.npz"]  # no temporaries left
    with zipfile.ZipFile(path) as z:
        assert z.testzip() is None
