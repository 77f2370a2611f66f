"""A population is checked when it is read and before it is written (``xcsf.population_checks``),
not trusted because its digest matches: each edit below carries a recomputed digest, and each is
refused with a ``ModelFileError`` naming the file and the array."""
from __future__ import annotations

import math
import re

import numpy as np
import pytest

from tests import _ckpt_child as child
from tests.xcsf._model_fuzz import read, write
from xcsf import XCSF
from xcsf.checkpoint import load_checkpoint
from xcsf.io import ModelFileError
from xcsf.population_checks import check_population, transforms


@pytest.fixture(scope="module")
def saved(tmp_path_factory):
    """A saved model and a checkpoint at iteration 400 of a 600-iteration fit."""
    folder = tmp_path_factory.mktemp("checks")
    x, y, c = child.fit_data()
    model = XCSF(n_max=40, random_state=5).fit(x, y, context=c, n_iter=2000)
    model.save(folder / "model.npz")
    def stop(model, iteration, errors):
        if iteration > 400:
            raise KeyboardInterrupt
    with pytest.raises(KeyboardInterrupt):   # the run stops after its checkpoint at 400
        XCSF(n_max=40, random_state=5).fit(x, y, context=c, n_iter=600, callback=stop, callback_every=100,
                                           checkpoint=folder / "ckpt.npz", checkpoint_every=400)
    return folder, model


def edited(src, dst, arrays=None, header=None):
    h, data = read(src)
    if arrays:
        data = {**data, **{k: f(data[k].copy()) for k, f in arrays.items()}}
    if header:
        header(h)
    write(dst, h, data)
    return dst


def put(index, value):
    def f(a):
        a[index] = value
        return a
    return f


def wrap(data_meta_numerosity):
    """The issue's crash: a numerosity of 2**63 - 1 and the recorded total set to the wrapped sum."""
    meta, num = data_meta_numerosity
    num[0] = 2 ** 63 - 1
    with np.errstate(over="ignore"):
        meta[1] = num[:meta[0]].sum()
    return meta, num


def _wrapped(src, dst):
    h, data = read(src)
    data["pop_meta"], data["pop_numerosity"] = wrap((data["pop_meta"].copy(), data["pop_numerosity"].copy()))
    write(dst, h, data)
    return dst


CASES = {   # name: (array edits, header edit, words of the refusal)
    "a numerosity of 0": ({"pop_numerosity": put(3, 0)}, None, r"pop_numerosity\[3\] is 0"),
    "a total that disagrees": ({"pop_meta": put(1, 39)}, None, r"pop_meta\[1\] records 39"),
    "an unknown flag": ({"pop_meta": put(2, 2)}, None, r"pop_meta\[2\] holds the compacting flag 2"),
    "a compacting flag without compaction": ({"pop_meta": put(2, 1)}, None, r"pop_meta\[2\]"),
    "n_macro beyond n_max + 1": ({"pop_meta": put(0, 42)}, None, r"pop_meta\[0\] holds 42"),
    "experience -1": ({"pop_experience": put(0, -1)}, None, r"pop_experience\[0\] is -1"),
    "experience beyond n_iter": ({"pop_experience": put(2, 2001)}, None, r"pop_experience\[2\] is 2001"),
    "a negative error": ({"pop_error": put(1, -0.5)}, None, r"pop_error\[1\] is -0\.5"),
    "a negative fitness": ({"pop_fitness": lambda a: -a}, None, r"pop_fitness\[0\] is -"),
    "a fitness above 1": ({"pop_fitness": put(4, 1.5)}, None, r"pop_fitness\[4\] is 1\.5"),
    "a set size below 1": ({"pop_set_size": put(5, 0.5)}, None, r"pop_set_size\[5\] is 0\.5"),
    "a negative stretch": ({"pop_stretch": put((6, 1), -0.1)}, None, r"pop_stretch\[6\] is -0\.1 \(element \(1,\)\)"),
    "a NaN time stamp": ({"pop_timestamp": put(0, np.nan)}, None, r"pop_timestamp\[0\] is nan"),
    "a time stamp beyond n_iter": ({"pop_timestamp": put(0, 2000.5)}, None, r"pop_timestamp\[0\] is 2000\.5"),
    "a fractional time stamp": ({"pop_timestamp": put(0, 10.5)}, None,   # an iteration is a whole number
                                r"pop_timestamp\[0\] is 10\.5: must be an iteration"),
    "an angle beyond 2 pi": ({"pop_angle": put((0, 0), 7.0)}, None, r"pop_angle\[0\] is 7\.0"),
    "a zeroed transform": ({"pop_transform": lambda a: np.zeros_like(a)}, None, r"pop_transform\[0\] is 0\.0"),
    "an asymmetric gain": ({"pop_gain": put((3, 0, 1), 5.0)}, None, r"pop_gain\[3\] .*not symmetric"),
    "a gain diagonal of 0": ({"pop_gain": put((3, 1, 1), 0.0)}, None,
                             r"pop_gain\[3\] has a diagonal|pop_gain\[3\] is 0\.0"),
    "a weight beyond 1e150": ({"pop_weights": put((0, 0, 0), 1e200)}, None, r"pop_weights\[0\] is 1e\+200"),
    "a centre beyond 1e150": ({"pop_center": put((0, 0), -1e200)}, None, r"pop_center\[0\] is -1e\+200"),
    "an infinite centre": ({"pop_center": put((1, 1), np.inf)}, None, r"pop_center\[1\] is inf"),
    "n_iter below the time stamps": (None, lambda h: h["fitted"].update(n_iter=10),
                                     r"pop_(experience|timestamp)\[\d+\]"),
    "n_iter beyond 2**53": (None, lambda h: h["fitted"].update(n_iter=2 ** 60), r"n_iter"),
    "a wrapped numerosity sum": ("wrap", None, r"pop_numerosity\[0\] is 9223372036854775807"),
    "a normalisation beyond the input range": ({"condition_low": put(0, 1e300)}, None, r"condition_low\[0\]"),
}


@pytest.mark.parametrize("case", sorted(CASES))
def test_an_edited_model_with_a_valid_digest_is_refused_naming_the_array(saved, tmp_path, case):
    folder, _ = saved
    arrays, header, words = CASES[case]
    path = tmp_path / "edited.npz"
    if arrays == "wrap":
        _wrapped(folder / "model.npz", path)
    else:
        edited(folder / "model.npz", path, arrays, header)
    with pytest.raises(ModelFileError, match=re.escape(str(path)) + ".*" + words):
        XCSF.load(path)


def test_an_edited_checkpoint_is_refused_before_the_resume(saved, tmp_path):
    """The wrapped numerosity crashed the resume (SIGSEGV); a position edited with the iteration
    count to 300 on a population of 400 iterations was resumed from 300; pending errors of another
    length went into the next report."""
    folder, _ = saved
    x, y, c = child.fit_data()
    resume = dict(n_iter=600, checkpoint_every=400, resume=True, callback=lambda *a: None, callback_every=100)
    bad = _wrapped(folder / "ckpt.npz", tmp_path / "wrapped.npz")
    with pytest.raises(ModelFileError, match=r"wrapped\.npz: pop_numerosity\[0\]"):
        load_checkpoint(bad, XCSF)    # what the resume reads first (in-process: no kernel runs)

    def back(h):
        h["checkpoint"]["position"] = h["fitted"]["n_iter"] = 300
    moved = edited(folder / "ckpt.npz", tmp_path / "moved.npz", header=back)
    with pytest.raises(ModelFileError, match=r"moved\.npz: pop_(experience|timestamp)\[\d+\] .* n_iter = 300"):
        load_checkpoint(moved, XCSF)
    pending = edited(folder / "ckpt.npz", tmp_path / "pending.npz",
                     arrays={"extra_pending_errors": lambda a: np.ones(7)})
    with pytest.raises(ModelFileError, match="inconsistent extra_pending_errors"):
        XCSF(n_max=40, random_state=5).fit(x, y, context=c, checkpoint=pending, **resume)


def test_the_checks_accept_what_the_library_writes(saved, tmp_path):
    folder, model = saved
    loaded = XCSF.load(folder / "model.npz")
    np.testing.assert_array_equal(loaded.population_.transform, model.population_.transform)
    check_population("memory", model.population_, model)
    # every kind of condition, and a model that compacted
    x = np.random.default_rng(0).random((300, 3))
    for kw in (dict(condition="interval"), dict(condition="axis_ellipsoid"),
               dict(compaction_iteration=300)):
        m = XCSF(n_max=30, random_state=0, **kw).fit(x, x.sum(1), n_iter=600)
        m.save(tmp_path / "m.npz")
        XCSF.load(tmp_path / "m.npz")


def test_transforms_are_the_kernels_transforms():
    from xcsf.conditions import AXIS_ELLIPSOID, ELLIPSOID, write_transform
    rng = np.random.default_rng(3)
    stretch, angle = rng.uniform(0.01, 2, (20, 4)), rng.uniform(0, 2 * math.pi, (20, 6))
    for kind in (ELLIPSOID, AXIS_ELLIPSOID):
        want = np.empty((20, 4, 4))
        for i in range(20):
            write_transform(want[i], stretch[i], angle[i], kind)
        np.testing.assert_allclose(transforms(stretch, angle, kind), want, rtol=1e-13, atol=1e-15)


def test_save_refuses_a_damaged_population_and_keeps_the_old_file(saved, tmp_path):
    folder, model = saved
    damaged = XCSF.load(folder / "model.npz")
    path = tmp_path / "m.npz"
    damaged.save(path)
    before = path.read_bytes()
    damaged.population_.experience[0] = -1
    with pytest.raises(ModelFileError, match=r"cannot save .*m\.npz: pop_experience\[0\] is -1"):
        damaged.save(path)
    assert path.read_bytes() == before and sorted(p.name for p in tmp_path.iterdir()) == ["m.npz"]
