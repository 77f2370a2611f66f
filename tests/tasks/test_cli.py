"""The command lines (xcsf-arm, and xcsf-experiments for the paper's arm figures): commands work, every
bad input is one line on stderr and a non-zero exit, the estimator's parameter names in every command."""

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from tasks.cli import experiments as experiments_cli
from tasks.cli.main import main
from tasks.learned.forward import ArmForwardModel
from tasks.learned.record import sidecar_path
from tasks.physics import hand_positions
from tasks.reaching import random_tests, save_tests
from tasks.training import train_arm_model

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def model_file(tmp_path_factory):
    path = tmp_path_factory.mktemp("model") / "m.npz"
    train_arm_model(3000, seed=0).save(path)
    return path


def _run(capsys, argv, command=main):
    rc = command(argv)
    out, err = capsys.readouterr()
    return rc, out, err


def _assert_one_line_error(capsys, argv, *fragments, command=main, prog="xcsf-arm"):
    rc, out, err = _run(capsys, argv, command)
    assert rc != 0, (argv, out, err)
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith(f"{prog}: error: "), err
    assert "Traceback" not in err
    for f in fragments:
        assert f in lines[0], (f, lines[0])
    return lines[0]


def test_help_runs_as_a_module():
    env = {**os.environ, "PYTHONPATH": str(ROOT), "MUJOCO_GL": "disable"}
    p = subprocess.run([sys.executable, "-m", "tasks.cli.main", "--help"], cwd=ROOT, env=env, capture_output=True,
                       text=True, timeout=120)
    assert p.returncode == 0, p.stderr
    for cmd in ("train", "reach", "compare", "demo", "adapt", "render", "conditions", "jacobians"):
        assert cmd in p.stdout
    assert "fig4" not in p.stdout  # the paper's figures are xcsf-experiments commands


def test_train_and_reach(tmp_path, capsys):
    model = tmp_path / "sub" / "m.npz"
    rc, out, err = _run(capsys, ["train", "--iterations", "1500", "--seed", "2", "--train-border", "0.1",
                                 "--no-progress", "--out", str(model)])
    assert rc == 0, err
    assert "prediction error" in out and "macro-classifiers" in out
    assert model.is_file() and not sidecar_path(model).exists()  # one file

    res = tmp_path / "r.json"
    rc, out, err = _run(capsys, ["reach", "--model", str(model), "--method", "pinv", "--test-border", "0.3",
                                 "--rows", "--out", str(res)])
    assert rc == 0, err
    assert "pinv" in out and "/78" in out
    data = json.loads(res.read_text())
    assert data["summary"]["n_tests"] == 78 and len(data["tests"]) == 78
    assert data["meta"]["method"] == "pinv" and data["meta"]["test_border"] == 0.3
    t0 = data["tests"][0]
    assert {"start", "goal", "success", "steps", "path_efficiency", "postures"} <= set(t0)
    assert np.allclose(t0["postures"][0], t0["start"])


def test_progress_messages_are_printed_with_verbose_only(tmp_path, capsys):
    """``-v``/``--verbose`` "log progress messages" (the parser's help): without it a command prints
    warnings only, with it its progress too, in the command's format."""
    import logging

    root = logging.getLogger()
    level = root.level
    try:
        argv = ["train", "--iterations", "50", "--n-max", "20", "--no-progress"]
        rc, _, err = _run(capsys, [*argv, "--out", str(tmp_path / "quiet.npz")])
        assert rc == 0 and "INFO" not in err and "training the arm forward model" not in err, err
        rc, _, err = _run(capsys, ["--verbose", *argv, "--out", str(tmp_path / "told.npz")])
        assert rc == 0 and "xcsf-arm: INFO: training the arm forward model: 50 iterations" in err, err
    finally:
        root.setLevel(level)


def test_a_sweep_run_in_this_process_leaves_the_progress_messages_on(monkeypatch):
    """A sweep's run holds the testbed's progress messages back while it runs, and a serial sweep
    runs in the caller's process: the level comes back after it (it once stayed at WARNING, and
    every later command of the process, or test, lost its --verbose messages)."""
    import logging

    from tasks.experiments import arm_runs

    seen = []
    monkeypatch.setitem(arm_runs._RUNNERS, "fig4", lambda spec: seen.append(logging.getLogger("tasks").level) or {})
    logger = logging.getLogger("tasks")
    before = logger.level
    try:
        logger.setLevel(logging.INFO)
        arm_runs._execute({"kind": "fig4"})
        assert seen == [logging.WARNING] and logger.level == logging.INFO
    finally:
        logger.setLevel(before)


def test_the_compaction_kind_reaches_the_model_and_the_figure_runs(tmp_path, capsys):
    model = tmp_path / "m.npz"
    rc, _, err = _run(capsys, ["train", "--iterations", "1200", "--compaction-iteration", "1000", "--compaction",
                               "closest", "--n-max", "200", "--no-progress", "--out", str(model)])
    assert rc == 0, err
    loaded = ArmForwardModel.load(model).xcsf
    assert loaded.compaction == "closest" and loaded.compaction_iteration == 1000
    from tasks.experiments.arm_runs import fig4_specs

    a = experiments_cli.build_parser().parse_args(["figure4", "--compaction", "accurate-ga"])
    assert a.compaction == "accurate-ga" and experiments_cli.build_parser().parse_args(["figure56"]).compaction is None
    names = {fig4_specs(1, xcsf_kwargs=kw)[0]["name"] for kw in (None, {"compaction": "matching"},
                                                                 {"compaction": "closest"})}
    assert len(names) == 2          # the default is named in the run's file name; another kind is another file
    rc, _, err = _run(capsys, ["train", "--iterations", "10", "--compaction", "lazy", "--out", str(model)])
    assert rc == 2 and "lazy" in err


def test_old_spellings_are_refused_with_the_new_ones(tmp_path, capsys):
    out = str(tmp_path / "m.npz")
    e = lambda argv, *f: _assert_one_line_error(capsys, argv, *f)  # noqa: E731
    e(["train", "--iterations", "10", "--compaction", "9000", "--out", out], "--compaction-iteration 9000")
    e(["train", "--iterations", "10", "--compaction-kind", "closest", "--out", out],
      "--compaction-kind is now --compaction")
    e(["fig4", "--runs", "1"], "'xcsf-arm fig4' is now 'xcsf-experiments figure4'")
    e(["fig56"], "'xcsf-arm fig56' is now 'xcsf-experiments figure56'")
    e(["figure7", "--method", "pinv"], "'xcsf-arm figure7' is now 'xcsf-experiments figure7'")
    x = lambda argv, *f: _assert_one_line_error(capsys, argv, *f, command=experiments_cli.main,  # noqa: E731
                                                prog="xcsf-experiments")
    x(["figure2", "--kind", "closest"], "--kind is now --compaction")
    x(["figure2", "--engine", "serial"], "--engine is now --backend")
    x(["figure2", "--compaction", "400000"], "--compaction-iteration 400000")
    x(["compaction", "--kinds", "closest"], "--kinds is now --compaction")


def test_reach_oracle_with_a_tests_file(tmp_path, capsys):
    tests = random_tests(5, 0.3, np.random.default_rng(4))
    tf = tmp_path / "t.json"
    save_tests(tests, tf)
    res = tmp_path / "r.json"
    rc, out, err = _run(capsys, ["reach", "--method", "oracle", "--tests", str(tf), "--out", str(res)])
    assert rc == 0, err
    data = json.loads(res.read_text())
    assert data["summary"]["n_tests"] == 5 and data["summary"]["n_success"] == 5
    assert data["meta"]["tests_file"] == str(tf)


def test_demo(tmp_path, capsys):
    out_dir = tmp_path / "demo"
    rc, out, err = _run(capsys, ["demo", "--iterations", "1500", "--out-dir", str(out_dir), "--no-progress"])
    assert rc == 0, err
    for method in ("transpose", "pinv", "oracle"):
        assert method in out
        assert (out_dir / f"reach-{method}.json").is_file()
    assert (out_dir / "model.npz").is_file() and (out_dir / "summary.json").is_file()
    summary = json.loads((out_dir / "summary.json").read_text())
    assert [s["method"] for s in summary["summaries"]] == ["transpose", "pinv", "oracle"]
    assert summary["summaries"][2]["n_success"] == 78
    assert "video" in out


def test_figure_commands(tmp_path, capsys):
    ex = experiments_cli.main
    rc, out, err = _run(capsys, ["figure4", "--runs", "1", "--iterations", "1000", "--compaction-iteration", "none",
                                 "--train-borders", "0.1", "--jobs", "1", "--no-progress",
                                 "--out", str(tmp_path / "f4")], ex)
    assert rc == 0, err
    assert (tmp_path / "f4" / "fig4.png").is_file() and "1 computed" in out
    rc, out, err = _run(capsys, ["figure56", "--runs", "1", "--iterations", "1000", "--compaction-iteration", "none",
                                 "--eval-every", "1000", "--test-borders", "0.3", "--methods", "pinv",
                                 "--max-steps", "100", "--jobs", "1", "--no-progress", "--out", str(tmp_path / "f5")],
                        ex)
    assert rc == 0, err
    assert (tmp_path / "f5" / "fig56.json").is_file() and "pinv" in out


def _tests_file(tmp_path, content, name="t.json"):
    p = tmp_path / name
    p.write_text(content if isinstance(content, str) else json.dumps(content))
    return str(p)


def test_bad_inputs_give_one_line(tmp_path, capsys, model_file):
    out = str(tmp_path / "r.json")
    m = str(model_file)
    e = lambda argv, *f: _assert_one_line_error(capsys, argv, *f)  # noqa: E731
    e([], "command")
    e(["fly"], "invalid choice")
    e(["train", "--iterations", "-5", "--out", out], "iterations", ">= 1")
    e(["train", "--iterations", "0", "--out", out], "iterations")
    e(["train", "--iterations", "ten", "--out", out], "integer")
    e(["train", "--iterations", "10"], "--out")
    e(["train", "--iterations", "10", "--train-border", "0.5", "--out", out], "border", "[0, 0.5)")
    e(["train", "--iterations", "10", "--train-border", "-0.1", "--out", out], "border")
    e(["train", "--iterations", "10", "--seed", "-1", "--out", out], "seed")
    e(["train", "--iterations", "10", "--plant", "wobbly", "--out", out], "plant")
    e(["train", "--iterations", "10", "--compaction-iteration", "-4", "--out", out], "compaction")
    e(["train", "--iterations", "10", "--out", str(tmp_path)], "folder")
    e(["reach", "--method", "pinv", "--out", out], "--model")
    e(["reach", "--method", "telepathy", "--model", m, "--out", out], "invalid choice")
    e(["reach", "--method", "pinv", "--model", str(tmp_path / "nope.npz"), "--out", out], "does not exist")
    e(["reach", "--method", "oracle", "--test-border", "0.7", "--out", out], "border")
    e(["reach", "--method", "oracle", "--max-steps", "0", "--out", out], "max-steps")

    # corrupt model files
    garbage = tmp_path / "garbage.npz"
    garbage.write_bytes(b"\x00\x01 not a model")
    e(["reach", "--method", "pinv", "--model", str(garbage), "--out", out], str(garbage))
    bare = tmp_path / "bare.npz"
    ArmForwardModel.load(model_file).xcsf.save(bare)  # an XCSF file without the arm record
    e(["reach", "--method", "pinv", "--model", str(bare), "--out", out], "sidecar")
    sidecar_path(bare).write_text("[1, 2")
    e(["reach", "--method", "pinv", "--model", str(bare), "--out", out], "JSON")

    # tests files
    r = ["reach", "--method", "oracle", "--out", out, "--tests"]
    e(r + [str(tmp_path / "none.json")], "not found")
    e(r + [_tests_file(tmp_path, "{oops")], "JSON")
    e(r + [_tests_file(tmp_path, {"start": [0, 0, 0], "goal": [1, 1]})], "list")
    e(r + [_tests_file(tmp_path, [])], "empty")
    e(r + [_tests_file(tmp_path, [{"start": [0, 0], "goal": [1, 1]}])], "test 0", "start")
    e(r + [_tests_file(tmp_path, [{"begin": [0, 0, 0], "goal": [1, 1]}])], "test 0")
    e(r + [_tests_file(tmp_path, [{"start": [0, 0, "x"], "goal": [1, 1]}])], "test 0")
    good = {"start": [10.0, 20.0, 30.0], "goal": [1.0, 2.0]}
    e(r + [_tests_file(tmp_path, [good, {"start": [0, 0, 0], "goal": [3.0, 3.0]}])], "test 1", "reach")
    e(r + [_tests_file(tmp_path, [good, good, {"start": [0, 0, 0], "goal": [-1.5, -3.0]}])], "test 2", "unreachable")
    e(r + [_tests_file(tmp_path, [good, {"start": [-70, 10, 10], "goal": [1.0, 2.0]}])], "test 1", "shoulder")
    e(r + [_tests_file(tmp_path, [{"start": [10, 160, 10], "goal": [1.0, 2.0]}])], "test 0", "elbow", "range")
    start = [10.0, 20.0, 30.0]
    here = hand_positions(np.array([start]))[0].tolist()
    e(r + [_tests_file(tmp_path, [{"start": start, "goal": here}])], "test 0", "already")

    # figures and demo
    x = lambda argv, *f: _assert_one_line_error(capsys, argv, *f, command=experiments_cli.main,  # noqa: E731
                                                prog="xcsf-experiments")
    f4 = ["figure4", "--jobs", "1", "--no-progress", "--out", str(tmp_path / "f4")]
    x(f4 + ["--runs", "0"], "runs")
    x(f4 + ["--compaction-iteration", "100"], "--iterations")
    x(f4 + ["--iterations", "1000", "2000", "--compaction-iteration", "500"], "one --compaction-iteration per")
    x(f4 + ["--train-borders", "0.5"], "border")
    x(["figure56", "--test-borders", "0.1", "0.6", "--out", str(tmp_path / "f5")], "border")
    x(["figure56", "--methods", "guess", "--out", str(tmp_path / "f5")], "invalid choice")
    x(["figure56", "--eval-every", "0", "--out", str(tmp_path / "f5")], "eval-every")
    e(["demo", "--iterations", "-3"], "iterations")
    notdir = tmp_path / "file"
    notdir.write_text("x")
    e(["demo", "--iterations", "10", "--out-dir", str(notdir)], "not a folder")
    assert not (tmp_path / "r.json").exists()  # nothing was written by a refused command


def test_command_lines_import_no_mujoco_before_a_command_runs():
    """--help and argument errors stay fast, and a render command can still pick EGL before MuJoCo loads."""
    code = ("import sys; import tasks.cli.main, tasks.cli.experiments; tasks.cli.main.build_parser(); "
            "tasks.cli.experiments.build_parser(); print('mujoco' in sys.modules)")
    p = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert p.returncode == 0 and p.stdout.strip() == "False", p.stderr
