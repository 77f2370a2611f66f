"""A write that fails says which file, why, and what is on disk now (issue 26, items 6 and 7): a
full disk is never a bare "[Errno 28] No space left on device". The old file is kept, no temporary
is left; ``train`` says whether the trained model is lost or which checkpoint keeps it; a
checkpoint that cannot be written says where training stopped and whether it can resume. A
checkpoint's pending errors are checked when it is read."""
import errno
import os

import numpy as np
import pytest

from tasks.cli.main import main
from tasks.training import train_arm_model
from tests._helpers import cli_refusal
from tests.xcsf._model_fuzz import read, write
from xcsf import ModelFileError
from xcsf._files import WriteError, atomic_path, atomic_write, write_json

_real_fsync = os.fsync


@pytest.fixture
def full_disk(monkeypatch):
    """``full_disk(name)``: from now on, syncing a temporary of a file called ``name`` fails with
    ENOSPC, as a full disk fails the write of the last blocks (every other file writes as usual)."""
    def fill(name):
        def fsync(fd):
            if f".{name}." in os.readlink(f"/proc/self/fd/{fd}"):
                raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
            return _real_fsync(fd)
        monkeypatch.setattr(os, "fsync", fsync)
    return fill


def test_a_failed_write_names_the_file_keeps_the_old_one_and_leaves_no_temporary(tmp_path, full_disk):
    old = tmp_path / "old.json"
    old.write_text("old")
    full_disk("old.json")
    with pytest.raises(WriteError) as e:
        write_json(old, {"a": 1})
    assert str(e.value) == f"cannot write {old}: No space left on device; the old file is kept"
    assert e.value.errno == errno.ENOSPC and old.read_text() == "old"
    full_disk("new.bin")
    with pytest.raises(OSError, match=r"new\.bin: No space left on device; no file was written"):
        atomic_write(tmp_path / "new.bin", lambda fh: fh.write(b"x"))

    def fail(fh):
        raise OSError(errno.EIO, "Input/output error")
    with pytest.raises(OSError, match=r"cannot write .*old\.json: Input/output error; the old file is kept"):
        atomic_write(old, fail)
    with pytest.raises(OSError, match=r"cannot write .*p\.png: No space left on device; no file was written"):
        with atomic_path(tmp_path / "p.png"):
            raise OSError(errno.ENOSPC, "No space left on device")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["old.json"]


def test_reach_on_a_full_disk_names_its_results_file_and_keeps_the_old_one(tmp_path, capsys, full_disk):
    out = tmp_path / "r.json"
    out.write_text("old results")
    full_disk("r.json")
    cli_refusal(capsys, ["reach", "--method", "oracle", "--test-border", "0.3", "--out", str(out)],
                f"cannot write {out}: No space left on device; the old file is kept", within_s=120)
    assert out.read_text() == "old results" and sorted(p.name for p in tmp_path.iterdir()) == ["r.json"]


def test_train_on_a_full_disk_says_whether_the_trained_model_is_lost(tmp_path, capsys, full_disk, monkeypatch):
    out, ckpt = tmp_path / "m.npz", tmp_path / "c.npz"
    argv = ["train", "--iterations", "300", "--n-max", "50", "--no-progress", "--out", str(out)]
    full_disk("m.npz")
    cli_refusal(capsys, argv, f"cannot write {out}: No space left on device; no file was written; the trained "
                "model (300 iterations) is lost", within_s=120)
    cli_refusal(capsys, argv + ["--checkpoint", str(ckpt)], "no file was written; the trained model is kept in the "
                f"checkpoint {ckpt} (iteration 300): free space and run the same command again", within_s=120)
    assert not out.exists()
    monkeypatch.setattr(os, "fsync", _real_fsync)
    assert main(argv + ["--checkpoint", str(ckpt)]) == 0  # the rerun takes the model from the checkpoint
    assert "resuming from iteration 300" in capsys.readouterr().out and out.exists()


def test_a_checkpoint_that_cannot_be_written_says_where_training_stopped(tmp_path, full_disk):
    ckpt = tmp_path / "c.npz"
    full_disk("c.npz")
    with pytest.raises(OSError, match=r"c\.npz: No space left on device; no file was written; training stopped at "
                                      "iteration 200: no checkpoint was kept to resume from"):
        train_arm_model(400, 0, n_max=50, checkpoint=ckpt, checkpoint_every=200, chunk=100)
    assert not ckpt.exists()


def test_an_arm_checkpoints_pending_errors_are_checked_when_it_is_read(tmp_path):
    """A checkpoint written between two callbacks holds the errors since the last one: as many as the
    iterations since then; any other count, or a value no error can have, is refused by name."""
    ckpt = tmp_path / "c.npz"
    seen = []

    def stop(model, iteration, errors):
        seen.append((iteration, len(errors)))
        if iteration >= 600:
            raise KeyboardInterrupt
    with pytest.raises(KeyboardInterrupt):
        train_arm_model(1000, 0, n_max=50, checkpoint=ckpt, checkpoint_every=500, callback=stop, callback_every=300,
                        chunk=100)
    header, arrays = read(ckpt)
    assert header["checkpoint"]["position"] == 500 and arrays["extra_pending_errors"].shape == (200,)
    resumed = []
    kwargs = dict(n_max=50, checkpoint=ckpt, checkpoint_every=500, resume=True, callback_every=300, chunk=100,
                  callback=lambda m, i, e: resumed.append((i, len(e))))
    for bad in (np.ones(7), np.full(200, np.nan), -np.ones(200), np.ones((200, 1))):
        write(tmp_path / "bad.npz", header, {**arrays, "extra_pending_errors": bad})
        with pytest.raises(ModelFileError, match=r"bad\.npz.* extra_pending_errors"):
            train_arm_model(1000, 0, **{**kwargs, "checkpoint": tmp_path / "bad.npz"})
    train_arm_model(1000, 0, **kwargs)
    assert resumed == [(600, 300), (900, 300), (1000, 100)]   # the first report holds the 200 saved errors
