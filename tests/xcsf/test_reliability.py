"""Reliability of the learner (issue 6): fits that checkpoint, die by SIGKILL and resume bit for
bit; model files that are written atomically and refused clearly when damaged; the committed
compatibility fixtures; RLS and fitness health over long runs."""
from __future__ import annotations

import functools
import json
import logging
import sys
import time
import zipfile
from pathlib import Path

import numpy as np
import pytest

from tests import _ckpt_child as child
from tests._helpers import SIGKILLED, assert_same_model, kill, run_child, start_child, wait_for
from xcsf import XCSF, ModelFileError
from xcsf.checkpoint import CheckpointMismatch, load_checkpoint
from xcsf.io import content_digest
from xcsf.population import Population

FIXTURES = Path(__file__).resolve().parents[1] / "fixtures"


# ================================================================================ checkpoints
def test_fit_killed_by_sigkill_resumes_bit_identical(tmp_path):
    ck = tmp_path / "fit.ckpt.npz"
    p = run_child("fit", ck, 1300)            # callbacks every 100; checkpoints at 500 and 1000
    assert p.returncode == SIGKILLED, p.stderr
    assert load_checkpoint(ck).state["position"] == 1000
    assert not list(tmp_path.glob("*.tmp"))   # killed between writes: no temporary file left
    seen = []
    resumed = child.fit(ck, seen=seen)
    full_seen = []
    full = child.fit(None, seen=full_seen)
    assert_same_model(resumed, full)
    # the resumed run called back from 1100 on, with the errors an uninterrupted run reports
    assert [it for it, _ in seen] == list(range(1100, 3001, 100))
    for (it, e), (it2, e2) in zip(seen, full_seen[10:]):
        assert it == it2
        np.testing.assert_array_equal(e, e2)
    x, _, c = child.fit_data()
    np.testing.assert_array_equal(resumed.predict(x, context=c), full.predict(x, context=c))
    # the final checkpoint is the final model; resuming from it again changes nothing
    again = child.fit(ck)
    assert_same_model(again, full)
    assert_same_model(XCSF.load(ck), full, errors=False)


def test_fit_survives_repeated_sigkill_at_random_moments(tmp_path):
    """The parent kills the child at random moments (between or during checkpoint writes), three
    times; each restart resumes from the last complete checkpoint."""
    ck = tmp_path / "long.ckpt.npz"
    rng = np.random.default_rng(0)
    positions = []
    for _ in range(3):
        before = ck.stat().st_mtime_ns if ck.exists() else None
        proc = start_child("long-fit", ck)
        wait_for(lambda: ck.exists() and ck.stat().st_mtime_ns != before, proc, what="a new checkpoint")
        time.sleep(rng.uniform(0.0, 0.1))
        kill(proc)
        positions.append(load_checkpoint(ck).state["position"])   # intact, whatever the moment
    assert positions == sorted(positions) and positions[0] >= child.LONG_FIT["checkpoint_every"]
    assert positions[-1] < child.LONG_FIT["n_iter"]
    assert_same_model(child.long_fit(ck), child.long_fit(None))


def test_checkpoint_refuses_other_runs_and_bad_arguments(tmp_path):
    x, y, c = child.fit_data()
    ck = tmp_path / "ck.npz"
    XCSF(n_max=60, random_state=5).fit(x, y, context=c, n_iter=800, checkpoint=ck, checkpoint_every=300)
    # the intermediate checkpoints were at 300 and 600; the last one at the end
    assert load_checkpoint(ck).state["position"] == 800
    cases = [
        (dict(n_iter=900), "n_iter"),
        (dict(n_iter=800, random_state=6), "params.random_state"),
        (dict(n_iter=800, tau=0.5), "params.tau"),
    ]
    for kw, name in cases:
        rs = kw.pop("random_state", 5)
        tau = kw.pop("tau", 0.4)
        with pytest.raises(CheckpointMismatch, match=name.replace(".", r"\.")):
            XCSF(n_max=60, random_state=rs, tau=tau).fit(x, y, context=c, checkpoint=ck, resume=True, **kw)
    with pytest.raises(CheckpointMismatch, match="data"):
        XCSF(n_max=60, random_state=5).fit(x, y + 1, context=c, n_iter=800, checkpoint=ck, resume=True)
    plain = tmp_path / "plain.npz"
    XCSF(n_max=60, random_state=5).fit(x, y, context=c).save(plain)
    with pytest.raises(ModelFileError, match="not a checkpoint"):
        XCSF(n_max=60, random_state=5).fit(x, y, context=c, checkpoint=plain, resume=True)
    with pytest.raises(ValueError, match="resume=True needs checkpoint"):
        XCSF().fit(x, y, context=c, resume=True)
    with pytest.raises(ValueError, match="checkpoint_every"):
        XCSF().fit(x, y, context=c, checkpoint=ck, checkpoint_every=0)
    with pytest.raises(FileNotFoundError):
        XCSF(n_max=60).fit(x, y, context=c, checkpoint=tmp_path / "no" / "ck.npz")
    # resume=True without a file starts from scratch and writes one
    fresh = tmp_path / "fresh.npz"
    a = XCSF(n_max=60, random_state=5).fit(x, y, context=c, n_iter=800, checkpoint=fresh, resume=True)
    assert_same_model(a, XCSF(n_max=60, random_state=5).fit(x, y, context=c, n_iter=800))


def test_checkpoint_of_a_newer_version_is_refused(tmp_path):
    x, y, c = child.fit_data()
    ck = tmp_path / "ck.npz"
    XCSF(n_max=30, random_state=0).fit(x, y, context=c, checkpoint=ck)
    newer = rewrite(ck, tmp_path / "newer.npz",
                    header=lambda h: {**h, "checkpoint": {**h["checkpoint"], "version": 99}})
    with pytest.raises(ModelFileError, match="newer version"):
        load_checkpoint(newer)


# ================================================================================ model files
def small_model(seed=0) -> XCSF:
    x, y, c = child.fit_data()
    return XCSF(n_max=40, random_state=seed).fit(x, y, context=c)


def rewrite(src: Path, dst: Path, header=None, arrays=None, resign=True) -> Path:
    """A copy of the model file ``src`` with its header JSON and/or arrays transformed."""
    with np.load(src) as z:
        data = {k: z[k] for k in z.files}
    h = json.loads(data["header"].tobytes().decode())
    if header is not None:
        h = header(h)
    if arrays is not None:
        data = arrays(data)
    if isinstance(h, dict) and "digest" in h and resign:
        # a file crafted with a matching digest, so the check under test is the one that refuses it
        h["digest"] = content_digest(h, {k: v for k, v in data.items() if k != "header"})
    data["header"] = np.frombuffer(json.dumps(h).encode() if not isinstance(h, bytes) else h, np.uint8)
    np.savez(dst, **data)
    return dst


def test_model_file_layout_is_the_documented_one(tmp_path):
    path = tmp_path / "m.npz"
    small_model().save(path)
    with zipfile.ZipFile(path) as z:
        names = set(z.namelist())
    assert names == {f"pop_{f}.npy" for f in Population._fields} | {
        "condition_low.npy", "condition_scale.npy", "header.npy"}
    with np.load(path) as z:
        header = json.loads(z["header"].tobytes().decode())
    assert header["format"] == "xcsf-model" and header["version"] == 1
    assert set(header) == {"format", "version", "params", "fitted", "rng_state", "rng_class", "digest"}
    assert set(header["fitted"]) == {"separated", "n_features_in", "n_context", "n_outputs",
                                     "single_output", "n_iter"}


def test_damaged_foreign_and_newer_files_are_refused(tmp_path):
    good = tmp_path / "good.npz"
    small_model().save(good)
    H = lambda f: dict(header=f)  # noqa: E731
    A = lambda f: dict(arrays=f)  # noqa: E731

    def drop(name):
        return lambda d: {k: v for k, v in d.items() if k != name}

    def put(name, value):
        return lambda d: {**d, name: value(d[name])}

    def nan_weights(w):
        w = w.copy()
        w[0, 0, 0] = np.nan
        return w

    cases = {
        "newer version": (H(lambda h: {**h, "version": 2}), "newer format version"),
        "version as text": (H(lambda h: {**h, "version": "1"}), "unknown format version"),
        "version true": (H(lambda h: {**h, "version": True}), "unknown format version"),
        "other format": (H(lambda h: {**h, "format": "something-else"}), "not an XCSF model file"),
        "header not an object": (H(lambda h: [1, 2]), "not a JSON object"),
        "header not JSON": (H(lambda h: b"\xff\xfe{"), "corrupt header"),
        "no params": (H(lambda h: {k: v for k, v in h.items() if k != "params"}), "params"),
        "bad param": (H(lambda h: {**h, "params": {**h["params"], "tau": 7}}), "tau"),
        "bad fitted": (H(lambda h: {**h, "fitted": {**h["fitted"], "n_outputs": 0}}), "n_outputs"),
        "bad rng": (H(lambda h: {**h, "rng_class": "os.system"}), "random generator"),
        "rng state": (H(lambda h: {**h, "rng_state": {"x": 1}}), "invalid content"),
        "missing array": (A(drop("pop_gain")), "missing arrays: pop_gain"),
        "no header": (A(drop("header")), "no header"),
        "wrong dtype": (A(put("pop_numerosity", lambda a: a.astype(np.float64))), "numerosity"),
        "wrong shape": (A(put("pop_weights", lambda a: a[:, :1])), "weights"),
        "NaN weights": (A(put("pop_weights", nan_weights)), r"pop_weights\[0\] is nan .*not finite"),
        "bad counts": (A(put("pop_meta", lambda a: a + 1)), r"pop_numerosity\[\d+\] is 0"),
        "bad scale": (A(put("condition_scale", lambda a: -a)), "condition_scale"),
    }
    refused = 0
    for name, (kw, words) in cases.items():
        if name == "no header":
            path = tmp_path / "noheader.npz"
            with np.load(good) as z:
                np.savez(path, **{k: z[k] for k in z.files if k != "header"})
        else:
            path = rewrite(good, tmp_path / f"{refused}.npz", **kw)
        with pytest.raises(ModelFileError, match=words):
            XCSF.load(path)
        refused += 1
    foreign = {"empty": b"", "text": b"hello, world\n", "json": b'{"format": "xcsf-model"}',
               "pickle": b"\x80\x04\x95", "zip of text": None}
    for name, content in foreign.items():
        path = tmp_path / f"foreign-{name.replace(' ', '_')}.npz"
        if content is None:
            with zipfile.ZipFile(path, "w") as z:
                z.writestr("readme.txt", "not numpy")
        else:
            path.write_bytes(content)
        with pytest.raises(ModelFileError):
            XCSF.load(path)
        refused += 1
    pickled = tmp_path / "objects.npz"
    np.savez(pickled, header=np.array([{"format": "xcsf-model"}], dtype=object))
    with pytest.raises(ModelFileError):      # object arrays need pickle: never loaded
        XCSF.load(pickled)
    with pytest.raises(FileNotFoundError, match="does not exist"):
        XCSF.load(tmp_path / "nothing-here.npz")
    with pytest.raises(IsADirectoryError, match="is a folder"):
        XCSF.load(tmp_path)                   # a folder is not a model file (named as one)
    assert refused == len(cases) + len(foreign)


def test_truncated_and_bit_flipped_files_are_refused_or_identical(tmp_path):
    """Every truncation is refused; every single-byte corruption is refused, or (in bytes no reader
    looks at, such as zip time stamps) gives the very same model."""
    good = tmp_path / "good.npz"
    model = small_model()
    model.save(good)
    raw = good.read_bytes()
    x, _, c = child.fit_data()
    expected = model.predict(x[:50], context=c[:50])
    bad = tmp_path / "bad.npz"
    lengths = sorted(set(np.linspace(0, len(raw) - 1, 80).astype(int)) | {len(raw) - 1, len(raw) - 22})
    for n in lengths:
        bad.write_bytes(raw[:n])
        with pytest.raises(ModelFileError):
            XCSF.load(bad)
    rng = np.random.default_rng(1)
    refused = same = 0
    for pos in rng.choice(len(raw), size=300, replace=False):
        damaged = bytearray(raw)
        damaged[pos] ^= int(rng.integers(1, 256))
        bad.write_bytes(bytes(damaged))
        try:
            loaded = XCSF.load(bad)
        except ModelFileError:
            refused += 1
        else:
            assert_same_model(loaded, model, errors=False)
            np.testing.assert_array_equal(loaded.predict(x[:50], context=c[:50]), expected)
            same += 1
    assert refused + same == 300 and refused > 250, (refused, same)


def _zip_with(src: Path, dst: Path, replace: dict) -> Path:
    """A copy of the archive ``src`` with members replaced or added (name -> .npy bytes, deflated)."""
    with zipfile.ZipFile(src) as z, zipfile.ZipFile(dst, "w", zipfile.ZIP_DEFLATED) as out:
        for info in z.infolist():
            if info.filename not in replace:
                out.writestr(info.filename, z.read(info))
        for name, data in replace.items():
            out.writestr(name, data)
    return dst


def _npy(array=None, header=None, data=b""):
    import io as _io
    buf = _io.BytesIO()
    if array is not None:
        np.lib.format.write_array(buf, array)
    else:
        np.lib.format.write_array_header_1_0(buf, header)
        buf.write(data)
    return buf.getvalue()


def test_members_are_sized_before_any_data_is_read(tmp_path, monkeypatch):
    """An oversized or inconsistent member is refused by name from the zip directory and its
    .npy header alone: no array data is read (a 5.6 MB file with a 3 GiB member of zeros cost
    21 s and 6.5 GB before the digest refused it; figures: benchmarks/big_member.py)."""
    import xcsf.io as xio
    good = tmp_path / "good.npz"
    small_model().save(good)
    reads = []
    real = np.lib.format.read_array
    monkeypatch.setattr(xio.np.lib.format, "read_array", lambda fh, **kw: reads.append(1) or real(fh, **kw))
    cases = {
        "a big member": ({"pop_gain.npy": _npy(np.zeros(2_000_000))},
                         r"array pop_gain is float64 \(2000000,\), expected float64 \(43, 2, 2\)"),
        "a header claiming more than the member holds": (
            {"pop_error.npy": _npy(header={"descr": "<f8", "fortran_order": False, "shape": (10 ** 9,)},
                                   data=b"\0" * 64)}, r"array pop_error declares float64 \(1000000000,\)"),
        "an unexpected member": ({"junk.npy": _npy(np.zeros(3))}, r"unexpected array junk"),
        "a long extra array": ({"extra_pending_errors.npy": _npy(np.zeros(5000))},
                               r"array extra_pending_errors is float64 \(5000,\), expected at most 700"),
        "an object array": ({"pop_fitness.npy": _npy(np.array([None] * 43, dtype=object))},
                            r"pop_fitness holds Python objects"),
        "a second header": ({"header.npy": _npy(np.zeros(3))}, r"corrupt header"),
    }
    for name, (members, words) in cases.items():
        bad = _zip_with(good, tmp_path / f"{name.replace(' ', '_')}.npz", members)
        reads.clear()
        with pytest.raises(ModelFileError, match=words):
            XCSF.load(bad)
        assert len(reads) <= 1, name      # the header at most
    with zipfile.ZipFile(good) as z:
        header = z.read("header.npy")
    twice = tmp_path / "twice.npz"
    with zipfile.ZipFile(good) as z, zipfile.ZipFile(twice, "w") as out, pytest.warns(UserWarning):
        for info in z.infolist():
            out.writestr(info.filename, z.read(info))
        out.writestr("header.npy", header)
    with pytest.raises(ModelFileError, match="member 'header.npy' twice"):
        XCSF.load(twice)
    reads.clear()
    XCSF.load(good)
    assert len(reads) == 16        # the header and the 15 arrays


def test_save_is_atomic_when_writing_fails(tmp_path, monkeypatch):
    import xcsf.io as xio

    path = tmp_path / "m.npz"
    old, new = small_model(0), small_model(1)
    old.save(path)
    before = path.read_bytes()

    def broken_savez(fh, **arrays):
        fh.write(b"PK\x03\x04 half a model")
        raise OSError("disk full")

    monkeypatch.setattr(xio.np, "savez", broken_savez)
    with pytest.raises(OSError, match="disk full"):
        new.save(path)
    monkeypatch.undo()
    assert path.read_bytes() == before and not list(tmp_path.glob("*.tmp"))
    assert_same_model(XCSF.load(path), old, errors=False)
    with pytest.raises(FileNotFoundError, match="folder"):
        old.save(tmp_path / "missing" / "m.npz")
    from sklearn.exceptions import NotFittedError
    with pytest.raises(NotFittedError):
        XCSF().save(tmp_path / "unfitted.npz")


def test_sigkill_while_saving_never_leaves_a_half_written_model(tmp_path):
    path = tmp_path / "m.npz"
    models = child.two_models()
    x, _, c = child.fit_data()
    expected = [m.predict(x[:50], context=c[:50]) for m in models]
    rng = np.random.default_rng(2)
    for _ in range(2):
        (tmp_path / "m.npz.ready").unlink(missing_ok=True)
        proc = start_child("save-loop", path)
        wait_for((tmp_path / "m.npz.ready").exists, proc, what="the save loop")
        time.sleep(rng.uniform(0.05, 0.3))
        kill(proc)
        loaded = XCSF.load(path)
        pred = loaded.predict(x[:50], context=c[:50])
        assert any(np.array_equal(pred, e) for e in expected)


# ================================================================================ compatibility
def fixture_models():
    return sorted(FIXTURES.glob("model_v*_*.npz"))


def test_committed_fixtures_keep_loading_with_identical_predictions():
    sys.path.insert(0, str(FIXTURES))
    try:
        import make_fixture
    finally:
        sys.path.remove(str(FIXTURES))
    paths = fixture_models()
    assert {p.name for p in paths} >= {"model_v1_separated.npz", "model_v1_classic.npz"}
    built = make_fixture.build()
    for path in paths:
        assert path.stat().st_size < 200_000
        version, kind = path.stem.split("_", 2)[1:]
        with np.load(FIXTURES / f"expected_{version}.npz") as z:
            expected = {k: z[k] for k in z.files}
        model = XCSF.load(path)
        _, predict, more = built[kind]
        np.testing.assert_array_equal(predict(model), expected[f"{kind}_predict"])
        more(model)   # learning goes on from the saved generator state, bit for bit
        np.testing.assert_array_equal(predict(model), expected[f"{kind}_after_partial_fit"])


def test_this_version_still_writes_the_fixture_models():
    """If this fails while the test above passes, learning changed: a fixture regenerated now would
    differ. Bump nothing; find the change (results must stay bit-identical)."""
    sys.path.insert(0, str(FIXTURES))
    try:
        import make_fixture
    finally:
        sys.path.remove(str(FIXTURES))
    for kind, (model, _, _) in make_fixture.build().items():
        assert_same_model(model, XCSF.load(FIXTURES / f"model_v1_{kind}.npz"), errors=False)


def test_a_file_without_a_compaction_kind_is_read_as_the_closest_kind_it_was_written_with(tmp_path):
    """Files written before ``compaction`` named a kind hold no such parameter; their compaction was
    the literal one (``'closest'``), not today's default. Such a file, compacting at the time, goes
    on learning exactly as the same model that names ``'closest'``, and unlike one of ``'matching'``."""
    from tests.xcsf._model_fuzz import read, write

    x, y, c = child.fit_data()
    model = XCSF(n_max=40, compaction="closest", compaction_iteration=300, random_state=5)
    model.fit(x[:500], y[:500], context=c[:500])
    model.save(tmp_path / "named.npz")
    header, data = read(tmp_path / "named.npz")
    assert header["params"]["compaction"] == "closest" and XCSF().compaction != "closest"
    files = {}
    for kind in (None, "matching"):
        edited = {**header, "params": {k: v for k, v in header["params"].items() if k != "compaction"}}
        if kind is not None:
            edited["params"]["compaction"] = kind
        files[kind] = tmp_path / f"{kind}.npz"
        write(files[kind], edited, data)
    named, old, matching = (XCSF.load(f) for f in (tmp_path / "named.npz", files[None], files["matching"]))
    assert old.get_params()["compaction"] == "closest"
    for m in (named, old, matching):
        m.partial_fit(x[500:], y[500:], context=c[500:])
    assert_same_model(old, named)
    assert not np.array_equal(matching.predict(x, context=c), named.predict(x, context=c))  # the kind matters here


# ================================================================================ numerical health
@functools.lru_cache(maxsize=None)
def _rls_kernel():
    import numba

    from xcsf.rls import rls_update

    @numba.njit(cache=False)
    def run(n, width, lam, delta, noise, seed, every, zero_input):
        np.random.seed(seed)
        p, m = 4, 2
        weights = np.zeros((1, m, p))
        gains = np.zeros((1, p, p))
        for i in range(p):
            gains[0, i, i] = delta
        coef = np.array([[0.3, 2.0, -1.0, 0.5], [-0.2, 0.7, 1.5, -2.5]])
        phi = np.empty(p)
        target = np.empty(m)
        scratch = np.empty(4 * p + p * p)
        snaps = np.empty((n // every, p, p))
        wsnaps = np.empty((n // every, m, p))
        for s in range(n):
            phi[0] = 1.0       # x0, then x - c of a classifier of this width
            for j in range(1, p):
                phi[j] = 0.0 if (zero_input and j == p - 1) else width * (2.0 * np.random.random() - 1.0)
            for o in range(m):
                acc = 0.0
                for j in range(p):
                    acc += coef[o, j] * phi[j]
                target[o] = acc + noise * np.random.standard_normal()
            rls_update(weights, gains, 0, phi, target, lam, delta, scratch)
            if (s + 1) % every == 0:
                snaps[(s + 1) // every - 1] = gains[0]
                wsnaps[(s + 1) // every - 1] = weights[0]
        return snaps, wsnaps, coef

    return run


@pytest.mark.parametrize("width, lam, zero_input", [
    (1e-3, 1.0, False),    # a narrow classifier (|x - c| <= 0.001), no forgetting
    (1e-6, 1.0, False),    # extremely narrow: the gain is ill-conditioned (eigenvalues 1e-6 .. 1e3)
    (1e-3, 0.999, True),   # forgetting with a never-excited input: the gain winds up (and resets)
])
def test_a_million_rls_updates_keep_the_gain_symmetric_positive_definite(width, lam, zero_input):
    n, every, noise = 1_000_000, 50_000, 1e-4
    snaps, wsnaps, coef = _rls_kernel()(n, width, lam, 1000.0, noise, 3, every, zero_input)
    assert np.all(np.isfinite(snaps)) and np.all(np.isfinite(wsnaps))
    for g in snaps:
        np.testing.assert_array_equal(g, g.T)            # exactly symmetric
        np.linalg.cholesky(g)                            # positive definite
        assert np.linalg.eigvalsh(g).min() > 0
    # the predictions on fresh inputs of the classifier's region stay finite and accurate
    rng = np.random.default_rng(4)
    phi = np.concatenate([np.ones((1000, 1)), width * rng.uniform(-1, 1, (1000, 3))], axis=1)
    if zero_input:
        phi[:, 3] = 0.0
    pred = phi @ wsnaps[-1].T
    assert np.all(np.isfinite(pred))
    assert np.abs(pred - phi @ coef.T).mean() < 5 * noise


def test_long_narrow_learning_keeps_every_gain_healthy():
    rng = np.random.default_rng(5)
    x = rng.uniform(0, 1, (5000, 2))
    y = np.sin(5 * x[:, 0]) * x[:, 1]
    model = XCSF(n_max=60, r0=0.02, random_state=0).fit(x, y, n_iter=200_000)
    pop, n = model.population_, model.n_macro_
    assert np.all(np.isfinite(pop.gain[:n])) and np.all(np.isfinite(pop.weights[:n]))
    for g in pop.gain[:n]:
        np.testing.assert_array_equal(g, g.T)
        np.linalg.cholesky(g)
    assert np.all(np.isfinite(model.predict(x)))


def test_huge_values_are_refused_not_turned_into_nan():
    from xcsf.estimator import MAX_ABS_VALUE
    x = np.array([[0.1], [0.5], [0.9]])
    with pytest.raises(ValueError, match="too large"):
        XCSF(n_max=10).fit(x, np.array([0.0, 1.7e308, 1.0]))
    with pytest.raises(ValueError, match="X has a value too large"):
        XCSF(n_max=10).fit(np.array([[0.1], [-1e200]]), np.array([0.0, 1.0]))
    edge = np.array([[0.1], [MAX_ABS_VALUE], [-MAX_ABS_VALUE]])     # the limit itself is accepted
    model = XCSF(n_max=10, random_state=0).fit(edge, np.array([0.0, 1e50, -1e50]), n_iter=50)
    assert np.all(np.isfinite(model.predict(edge))) and np.all(np.isfinite(model.population_.gain))
    with pytest.raises(ValueError, match="too large"):
        model.predict(np.array([[1e151]]))


def test_accuracies_that_all_underflow_give_a_defined_fitness():
    """With a large nu (or errors above about 1e61 * eps0 at nu = 5) every accuracy
    alpha * (eps0 / error) ** nu of a match set underflows to 0, and the relative accuracy would be
    0 / 0: the kernel falls back to the numerosity share (the relative accuracy of equal accuracies)."""
    rng = np.random.default_rng(0)
    x = rng.uniform(size=(500, 1))
    y = 10 * rng.normal(size=500)
    for kw, target in ((dict(nu=200.0), y), ({}, 1e70 * y)):
        model = XCSF(n_max=20, random_state=0, **kw).fit(x, target)
        assert np.all(np.isfinite(model.population_.fitness)) and np.all(np.isfinite(model.predict(x)))


# ================================================================================ logging
def test_resuming_is_logged(tmp_path, caplog):
    x, y, c = child.fit_data()
    ck = tmp_path / "ck.npz"
    XCSF(n_max=30, random_state=0).fit(x, y, context=c, n_iter=500, checkpoint=ck, checkpoint_every=200)
    with caplog.at_level(logging.INFO, logger="xcsf"):
        XCSF(n_max=30, random_state=0).fit(x, y, context=c, n_iter=500, checkpoint=ck, resume=True)
    assert any(r.name == "xcsf.estimator" and "resuming fit" in r.getMessage() for r in caplog.records)
