"""Outputs are checked before any work, written through links, never over devices; '-' is stdout
for JSON; Ctrl-C is one line and 130; a crash's temporaries go at the next write (issue 15, items
3, 4, 7, 8)."""

import json
import os
import time

import numpy as np
import pytest

from tasks.cli._args import EXIT_INTERRUPTED, Parser, run_command
from tasks.cli.main import main
from tasks.reaching import random_tests, save_tests
from tests._helpers import cli_refusal
from xcsf._files import atomic_write, clean_stale_temporaries, write_json

NEVER = ["--iterations", str(10 ** 9), "--no-progress"]   # would run for days if the check came after


def _error(capsys, argv, *fragments, command=main, prog="xcsf-arm"):
    return cli_refusal(capsys, argv, *fragments, command=command, prog=prog)


@pytest.fixture
def tests_file(tmp_path):
    path = tmp_path / "tests.json"
    save_tests(random_tests(3, 0.3, np.random.default_rng(0)), path)
    return str(path)


def test_train_checks_its_outputs_before_training(tmp_path, capsys):
    blocker = tmp_path / "a-file"
    blocker.write_text("x")
    _error(capsys, ["train", *NEVER, "--out", str(blocker / "m.npz")], f"{blocker} is a file, not a folder")
    _error(capsys, ["train", *NEVER, "--out", "/proc/xcsf-cannot-write-here.npz"],
           "/proc/xcsf-cannot-write-here.npz", "not writable")
    _error(capsys, ["train", *NEVER, "--out", str(tmp_path / "dir") + "/"], "ends in '/'")
    assert not (tmp_path / "dir").exists()
    _error(capsys, ["train", *NEVER, "--out", str(tmp_path)], "folder")
    _error(capsys, ["train", *NEVER, "--out", "-"], "binary")
    _error(capsys, ["train", *NEVER, "--out", str(tmp_path / "other.npz.arm.json")], ".arm.json")
    _error(capsys, ["train", *NEVER, "--out", "/dev/null"], "character device")
    _error(capsys, ["train", *NEVER, "--out", str(tmp_path / "m.npz"), "--checkpoint", str(blocker / "c")],
           "--checkpoint", "is a file")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a-file"]
    from tasks.cli import experiments

    _error(capsys, ["figure4", "--runs", "1", "--out", str(blocker)], "not a folder", command=experiments.main,
           prog="xcsf-experiments")
    _error(capsys, ["demo", "--out-dir", str(blocker)], "not a folder")


def test_reach_writes_json_to_stdout_and_through_links(tmp_path, capsys, tests_file):
    rc = main(["reach", "--method", "oracle", "--tests", tests_file, "--out", "-"])
    out, err = capsys.readouterr()
    assert rc == 0, err
    data = json.loads(out)                       # stdout is the JSON alone; the table went to stderr
    assert data["summary"]["n_tests"] == 3 and "oracle" in err
    assert not (tmp_path / "-").exists() and not os.path.exists("-")
    real = tmp_path / "real.json"
    real.write_text("{}")
    link = tmp_path / "link.json"
    link.symlink_to(real)
    assert main(["reach", "--method", "oracle", "--tests", tests_file, "--out", str(link)]) == 0
    assert link.is_symlink() and json.loads(real.read_text())["summary"]["n_tests"] == 3
    devlink = tmp_path / "dev.json"
    devlink.symlink_to("/dev/null")
    capsys.readouterr()
    _error(capsys, ["reach", "--method", "oracle", "--tests", tests_file, "--out", str(devlink)],
           "character device")
    assert devlink.is_symlink()


def test_a_crashed_writers_temporaries_go_at_the_next_write_never_a_live_writers(tmp_path):
    target = tmp_path / "m.json"
    dead = tmp_path / ".m.json.999999999.abcd1234.tmp"     # a process id that cannot exist
    old = tmp_path / ".m.json.zz99yy88.tmp"                # the earlier pattern, an hour old
    live = tmp_path / f".m.json.{os.getpid()}.live1234.tmp"
    other = tmp_path / ".m.json.arm.json.999999999.abcd1234.tmp"  # another target's
    for p in (dead, old, live, other):
        p.write_bytes(b"partial")
    os.utime(old, (time.time() - 3600, time.time() - 3600))
    write_json(target, {"a": 1})
    assert json.loads(target.read_text()) == {"a": 1}
    assert not dead.exists() and not old.exists()
    assert live.exists() and other.exists()
    assert clean_stale_temporaries(tmp_path / "m.json.arm.json") == [other]


def test_atomic_write_refuses_devices_and_folders(tmp_path):
    with pytest.raises(ValueError, match="character device"):
        atomic_write("/dev/null", lambda fh: fh.write(b"x"))
    with pytest.raises(IsADirectoryError, match="folder"):
        atomic_write(tmp_path, lambda fh: fh.write(b"x"))


def _command(exc):
    def run(args):
        raise exc
    parser = Parser(prog="p")
    sub = parser.add_subparsers(dest="command")
    sub.add_parser("go")
    return lambda: run_command("p", parser, {"go": run}, ["go"])


def test_ctrl_c_inside_compiled_code_is_an_interrupt(capsys):
    try:
        try:
            raise KeyboardInterrupt
        except KeyboardInterrupt as k:
            raise SystemError("CPUDispatcher(<function match_sets>) returned a result with an "
                              "exception set") from k
    except SystemError as e:
        numba_style = e
    for exc in (KeyboardInterrupt(), numba_style):
        assert _command(exc)() == EXIT_INTERRUPTED
        assert capsys.readouterr().err == "p: interrupted\n"
    assert _command(SystemError("other"))() == 2
    assert capsys.readouterr().err.count("\n") == 1
    assert _command(SystemExit("a library gave up"))() == 2
    assert capsys.readouterr().err == "p: error: a library gave up\n"


def test_another_gl_backend_is_refused_by_name_before_any_work(tmp_path, capsys, monkeypatch):
    monkeypatch.setenv("MUJOCO_GL", "osmesa")
    line = _error(capsys, ["render", "--method", "oracle", "--test", "0", "--out", str(tmp_path / "videos")],
                  "MUJOCO_GL='osmesa'", "set MUJOCO_GL=egl")
    assert "{!r}" not in line and "install" not in line
    assert not list(tmp_path.iterdir())
