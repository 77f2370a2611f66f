"""Reliability (issue 6): checkpoints that survive SIGKILL, model files that are written atomically
and refused clearly when damaged, a committed compatibility fixture, a sweep worker that dies,
RLS health over a million updates, reaching outcomes at the joint limits, dm_control's own
environment checks and wrappers, logging instead of prints, type hints on the public API."""
from __future__ import annotations

import ast
import functools
import inspect
import json
import logging
import os
import signal
import subprocess
import sys
import time
import zipfile
from pathlib import Path

import numpy as np
import pytest

import _ckpt_child as child
from xcsf import XCSF, ModelFileError
from xcsf.checkpoint import CheckpointMismatch, load_checkpoint
from xcsf.population import Population

ROOT = Path(__file__).resolve().parents[1]
FIXTURES = Path(__file__).resolve().parent / "fixtures"
CHILD = Path(child.__file__).resolve()
ENV = {**os.environ, "PYTHONPATH": str(ROOT), "MUJOCO_GL": "disable"}
SIGKILLED = -signal.SIGKILL


def assert_same_model(a: XCSF, b: XCSF, errors: bool = True) -> None:
    """Bit for bit: every population array, the counters, the normalisation, the generator state."""
    for f in Population._fields:
        np.testing.assert_array_equal(getattr(a.population_, f), getattr(b.population_, f), err_msg=f)
        assert getattr(a.population_, f).dtype == getattr(b.population_, f).dtype
    assert a.n_iter_ == b.n_iter_
    np.testing.assert_array_equal(a.condition_low_, b.condition_low_)
    np.testing.assert_array_equal(a.condition_scale_, b.condition_scale_)
    assert a.rng_.bit_generator.state == b.rng_.bit_generator.state
    pa, pb = a.get_params(), b.get_params()
    for params in (pa, pb):    # a Generator seed is not stored (its state is)
        if isinstance(params["random_state"], np.random.Generator):
            params["random_state"] = None
    assert pa == pb
    if errors:
        np.testing.assert_array_equal(a.train_errors_, b.train_errors_)


def run_child(*args, timeout=120) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, str(CHILD), *map(str, args)], cwd=ROOT, env=ENV,
                          capture_output=True, text=True, timeout=timeout)


def start_child(*args) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, str(CHILD), *map(str, args)], cwd=ROOT, env=ENV,
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)


def wait_for(predicate, proc, timeout=120.0, what="condition"):
    t0 = time.monotonic()
    while not predicate():
        if proc is not None and proc.poll() is not None:
            raise AssertionError(f"child ended (rc {proc.returncode}) before {what}: {proc.stderr.read()!r}")
        if time.monotonic() - t0 > timeout:
            raise AssertionError(f"timed out waiting for {what}")
        time.sleep(0.005)


def kill(proc) -> None:
    proc.send_signal(signal.SIGKILL)
    proc.wait(timeout=60)
    assert proc.returncode == SIGKILLED, proc.returncode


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


def test_train_arm_model_killed_by_sigkill_resumes_bit_identical(tmp_path):
    ck = tmp_path / "arm.ckpt.npz"
    p = run_child("arm", ck, 4000)            # checkpoints at 1000, 2000, 3000; killed at 4000
    assert p.returncode == SIGKILLED, p.stderr
    assert load_checkpoint(ck).state["position"] == 3000
    seen, resumed_at = [], []
    from tasks.forward_model import train_arm_model
    resumed = train_arm_model(child.ARM["n_iter"], child.ARM["seed"], n_max=child.ARM["n_max"],
                              callback=lambda m, it, e: seen.append(it), callback_every=1000,
                              checkpoint=ck, checkpoint_every=1000, resume=True,
                              on_resume=resumed_at.append)
    assert resumed_at == [3000] and seen == [4000, 5000, 6000]
    full = child.arm(None, with_callback=False)
    assert_same_model(resumed.xcsf, full.xcsf, errors=False)
    assert resumed.joint_scale_deg == full.joint_scale_deg and resumed.info == full.info


def test_cli_train_killed_by_sigkill_resumes_bit_identical(tmp_path, capsys):
    from tasks.cli import main
    from tasks.forward_model import ArmForwardModel, train_arm_model

    ck, out = tmp_path / "ck" / "train.ckpt.npz", tmp_path / "m.npz"
    argv = ["train", "--iterations", "5000", "--seed", "3", "--n-max", "100", "--no-progress",
            "--out", str(out), "--checkpoint", str(ck), "--checkpoint-every", "1000"]
    proc = subprocess.Popen([sys.executable, "-m", "tasks.cli", *argv], cwd=ROOT, env=ENV,
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    wait_for(ck.exists, proc, what="the first checkpoint")
    kill(proc)
    killed_at = load_checkpoint(ck).state["position"]
    assert 1000 <= killed_at < 5000 and not out.exists()
    assert main(argv) == 0
    text = capsys.readouterr().out
    assert f"resuming from iteration {killed_at}" in text and f"resumed at iteration {killed_at}" in text
    full = train_arm_model(5000, 3, n_max=100)
    assert_same_model(ArmForwardModel.load(out).xcsf, full.xcsf, errors=False)
    # a rerun with other options refuses the checkpoint in one line that names the difference
    assert main([*argv[:4], "4", *argv[5:]]) != 0
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "config.seed" in err[0] and "another run" in err[0]
    assert main(["train", "--iterations", "10", "--out", str(out), "--checkpoint-every", "5"]) != 0
    assert "needs --checkpoint" in capsys.readouterr().err
    assert main(["train", "--iterations", "10", "--out", str(out), "--checkpoint", str(out)]) != 0
    assert "different files" in capsys.readouterr().err
    assert main(["train", "--iterations", "10", "--out", str(out), "--checkpoint", str(tmp_path)]) != 0
    assert "folder" in capsys.readouterr().err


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
    # checkpoints of the arm trainer check their configuration too
    from tasks.forward_model import train_arm_model
    arm_ck = tmp_path / "arm.npz"
    train_arm_model(1000, 1, n_max=50, checkpoint=arm_ck)
    with pytest.raises(CheckpointMismatch, match=r"config\.seed"):
        train_arm_model(1000, 2, n_max=50, checkpoint=arm_ck, resume=True)
    with pytest.raises(CheckpointMismatch, match="kind"):   # an XCSF.fit checkpoint is not an arm one
        train_arm_model(1000, 1, n_max=50, checkpoint=ck, resume=True)
    with pytest.raises(ValueError, match="checkpoint_every"):
        train_arm_model(10, 1, checkpoint=arm_ck, checkpoint_every=0)
    with pytest.raises(ValueError, match="resume=True needs"):
        train_arm_model(10, 1, resume=True)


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


def rewrite(src: Path, dst: Path, header=None, arrays=None) -> Path:
    """A copy of the model file ``src`` with its header JSON and/or arrays transformed."""
    with np.load(src) as z:
        data = {k: z[k] for k in z.files}
    h = json.loads(data["header"].tobytes().decode())
    if header is not None:
        h = header(h)
    if arrays is not None:
        data = arrays(data)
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
    assert set(header) == {"format", "version", "params", "fitted", "rng_state", "rng_class"}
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
        "NaN weights": (A(put("pop_weights", nan_weights)), "NaN"),
        "bad counts": (A(put("pop_meta", lambda a: a + 1)), "inconsistent"),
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
    with pytest.raises(FileNotFoundError):
        XCSF.load(tmp_path)                   # a folder is not a model file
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


# ================================================================================ sweeps
def test_pool_reruns_only_the_runs_of_the_dead_worker(tmp_path):
    from tasks.pool import WorkerDied, run_in_processes

    items = [("a", str(tmp_path), False), ("b", str(tmp_path), True), ("c", str(tmp_path), False),
             ("d", str(tmp_path), "always")]
    results = {}

    def on_done(item, fut):
        try:
            results[item[0]] = fut.result()
        except WorkerDied as exc:
            results[item[0]] = exc

    run_in_processes(child.pool_job, items, jobs=1, on_done=on_done)
    assert results["a"] == "aa" and results["b"] == "bb" and results["c"] == "cc"
    assert isinstance(results["d"], WorkerDied) and "died" in str(results["d"])
    starts = [ln.split()[1] for ln in (tmp_path / "log.txt").read_text().splitlines() if ln.startswith("start")]
    # a finished before b killed the worker: it is not run again; b died once and was rerun alone;
    # c and d never started in the broken pool; d kills its own worker too: WorkerDied
    assert starts.count("a") == 1 and starts.count("b") == 2 and starts.count("c") == 1
    assert starts.count("d") == 1


def test_sweep_whose_worker_is_killed_reruns_only_its_unfinished_runs(tmp_path, monkeypatch):
    import tasks.experiments as ex
    from tasks.experiments import RunSpec, run_one, run_sweep, spec_path

    specs = [RunSpec(function="f1", k=2, m=1, a=1.0, b=1.0, n_max=40, iterations=600,
                     compaction_iteration=None, eval_every=300, n_test=50, seed=s) for s in (0, 1, 2)]
    logs = tmp_path / "log"
    logs.mkdir()
    monkeypatch.setenv("XCSF_TEST_KILL_DIR", str(logs))
    monkeypatch.setattr(ex, "run_one", child.sweep_run_one)
    recs = run_sweep(specs, tmp_path / "out", engine="process", jobs=1, progress=False)
    starts = [ln.split()[1] for ln in (logs / "log.txt").read_text().splitlines()]
    assert starts.count("0") == 1 and starts.count("1") == 2 and starts.count("2") == 1
    monkeypatch.setattr(ex, "run_one", run_one)
    for spec, rec in zip(specs, recs):
        assert spec_path(spec, tmp_path / "out").is_file()
        assert rec["curves"] == run_one(spec)["curves"]   # the rerun is the same run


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


# ================================================================================ reaching loop
class _WrongShoulderModel:
    """The true Jacobian with the shoulder column's sign flipped: the controller drives the shoulder
    the wrong way, into its limit."""

    def jacobians(self, posture_deg):
        from tasks import arm
        J = arm.analytic_jacobian(posture_deg).copy()
        J[:, 0] *= -1
        return J[None], np.ones(1), np.ones(1)


def test_reaching_ends_with_an_outcome_when_steps_would_leave_the_joint_ranges():
    from tasks import arm
    from tasks.reaching import suite_tests
    from tasks.suite import OUTCOMES, reach

    lo, hi = arm.JOINT_RANGES_DEG.T
    outcomes = []
    for test in suite_tests(0.1)[::9]:
        for method in ("pinv", "transpose", "zero"):
            rec = reach(_WrongShoulderModel(), test, method, max_steps=300)
            assert rec["outcome"] in OUTCOMES
            postures = np.array(rec["postures"])
            assert np.all(postures >= lo - 1e-6) and np.all(postures <= hi + 1e-6)
            outcomes.append(rec["outcome"])
    assert "stalled" in outcomes      # pushed against a limit, detected, not an exception


def test_reaching_with_a_real_model_without_classifiers_is_no_model(tmp_path):
    from tasks.forward_model import train_arm_model
    from tasks.reaching import suite_tests
    from tasks.suite import reach

    model = train_arm_model(1, seed=0, n_max=10)
    model.xcsf.population_.meta[:2] = 0            # an empty population
    rec = reach(model, suite_tests(0.3)[5], "pinv")
    assert rec["outcome"] == "no_model" and rec["steps"] == 0 and not rec["success"]


def test_arm_model_refuses_postures_outside_its_ranges():
    from tasks.forward_model import RANGE_SLACK_DEG, train_arm_model
    from tasks.reaching import ReachTest
    from tasks.suite import reach

    model = train_arm_model(300, seed=0, n_max=30)
    for posture, words in [([151.0, 10, 10], "shoulder angle 151"), ([0, -0.5, 10], "elbow"),
                           ([0, 10, 150.02], "wrist"), ([np.nan, 1, 1], "NaN"), ([1, 2], "3 joint angles"),
                           ("abc", "joint angles")]:
        with pytest.raises(ValueError, match=words):
            model.jacobians(posture)
    model.jacobians([150.0 + RANGE_SLACK_DEG / 2, 0.0, -10.0])     # round-off at the ends is fine
    with pytest.raises(ValueError, match="outside the model's range"):
        model.predict_hand_change([[0, 0, 0], [200, 0, 0]], np.zeros((2, 3)))
    with pytest.raises(ValueError, match="joint changes per posture"):
        model.predict_hand_change([[0, 0, 0]], np.zeros((2, 3)))
    assert model.predict_hand_change([[0, 10, 0]], [[0.1, 0, 0]]).shape == (1, 2)
    with pytest.raises(ValueError, match="shoulder angle 200"):
        reach(model, ReachTest(start=[200.0, 0.0, 0.0], goal=[1.0, 1.0]), "pinv")


# ================================================================================ dm_control
from absl.testing import absltest  # noqa: E402
from dm_env import test_utils  # noqa: E402


class TestReachEnvironmentContract(test_utils.EnvironmentTestMixin, absltest.TestCase):
    """dm_env's own interface checks on the reaching environment inside dm_control's action-noise
    wrapper; the action sequence runs through two episode ends (step budget 25)."""

    def make_object_under_test(self):
        from dm_control.suite.wrappers import action_noise

        from tasks import reaching
        return action_noise.Wrapper(reaching.load("reach", test=3, max_steps=25), scale=0.05)

    def make_action_sequence(self):
        rng = np.random.default_rng(0)
        for _ in range(60):
            yield rng.uniform(-1.8, 1.8, 3)


def test_dm_control_loop_with_action_scale_wrapper_reaches_the_goal():
    from dm_control.suite.wrappers import action_scale

    from tasks import reaching
    env = action_scale.Wrapper(reaching.load("reach", test=40), minimum=-1.0, maximum=1.0)
    spec = env.action_spec()
    np.testing.assert_array_equal(spec.minimum, -1.0)
    ts, steps, rewards = env.reset(), 0, []
    while not ts.last():
        u = np.linalg.pinv(env.physics.hand_jacobian()) @ ts.observation["to_target"]
        ts = env.step(u / np.linalg.norm(u))       # [-1, 1] -> 1.8 degrees
        rewards.append(ts.reward)
        steps += 1
    assert ts.discount == 0.0 and ts.reward == 1.0 and steps < 300
    assert rewards.count(1.0) == 1
    assert env.reset().first()                     # and the loop can go on


def test_dm_control_environment_refuses_bad_actions():
    from tasks import reaching
    env = reaching.load("reach", test=0)
    env.reset()
    for bad in ([np.nan, 0, 0], [1.0, 2.0], "left"):
        with pytest.raises(ValueError, match="action"):
            env.step(bad)


# ================================================================================ logging, hints
LIBRARY = [p for d in ("xcsf", "control", "tasks") for p in sorted((ROOT / d).glob("*.py"))]
CLI_MODULES = {"cli.py", "experiments_cli.py", "render_cli.py"}


def _is_main_guard(node) -> bool:
    return (isinstance(node, ast.If) and isinstance(node.test, ast.Compare)
            and isinstance(node.test.left, ast.Name) and node.test.left.id == "__name__")


def test_library_code_logs_instead_of_printing():
    """No print() in library code: the command-line front ends (and a module's own
    ``if __name__ == "__main__":`` block) print their tables and results on purpose."""
    offenders = []
    for path in LIBRARY:
        if path.name in CLI_MODULES:
            continue
        tree = ast.parse(path.read_text())
        tree.body = [n for n in tree.body if not _is_main_guard(n)]
        for node in ast.walk(tree):
            if isinstance(node, ast.Call) and isinstance(node.func, ast.Name) and node.func.id == "print":
                offenders.append(f"{path.relative_to(ROOT)}:{node.lineno}")
    assert offenders == []


def test_resuming_is_logged(tmp_path, caplog):
    x, y, c = child.fit_data()
    ck = tmp_path / "ck.npz"
    XCSF(n_max=30, random_state=0).fit(x, y, context=c, n_iter=500, checkpoint=ck, checkpoint_every=200)
    with caplog.at_level(logging.INFO, logger="xcsf"):
        XCSF(n_max=30, random_state=0).fit(x, y, context=c, n_iter=500, checkpoint=ck, resume=True)
    assert any(r.name == "xcsf.estimator" and "resuming fit" in r.getMessage() for r in caplog.records)


def _public_callables():
    from control import inverse
    from tasks import forward_model, reaching, suite
    from xcsf import checkpoint, io

    out = [getattr(XCSF, n) for n in ("__init__", "fit", "partial_fit", "predict", "score", "match_set",
                                       "local_models", "classifiers", "summary", "save", "set_params")]
    out.append(XCSF.load.__func__)
    out += [io.write_model_file, io.read_model_file]
    out += [getattr(checkpoint, n) for n in checkpoint.__all__ if inspect.isfunction(getattr(checkpoint, n))]
    out += [getattr(forward_model, n) for n in forward_model.__all__
            if inspect.isfunction(getattr(forward_model, n))]
    out += [f for n, f in vars(forward_model.ArmForwardModel).items()
            if inspect.isfunction(f) and not n.startswith("_")]
    out += [getattr(suite, n) for n in suite.__all__ if inspect.isfunction(getattr(suite, n))]
    out += [getattr(reaching, n) for n in ("suite_tests", "load_tests", "save_tests", "random_tests",
                                            "reach", "load")]
    out += [inverse.make_controller, inverse.step_direction, inverse.rescale]
    return out


def test_public_api_has_type_hints():
    missing = []
    for fn in _public_callables():
        sig = inspect.signature(fn)
        for name, p in sig.parameters.items():
            if name in ("self", "cls") or p.kind in (p.VAR_POSITIONAL, p.VAR_KEYWORD):
                continue
            if p.annotation is inspect.Parameter.empty:
                missing.append(f"{fn.__qualname__}({name})")
        if sig.return_annotation is inspect.Signature.empty and fn.__name__ != "__init__":
            missing.append(f"{fn.__qualname__} -> ?")
    assert missing == []


def test_api_page_documents_the_public_api():
    text = (ROOT / "docs" / "API.md").read_text()
    for word in ("XCSF(", "fit(", "partial_fit(", "predict(", "score(", "save(", "load(", "match_set(",
                 "local_models(", "classifiers(", "summary(", "checkpoint", "xcsf-model", "version",
                 "train_arm_model(", "ArmForwardModel", "run_suite(", "make_controller(", "xcsf-arm train",
                 "xcsf-arm reach", "ModelFileError", "CheckpointMismatch"):
        assert word in text, word
