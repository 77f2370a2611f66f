"""A command never writes over what it reads (issue 26, item 3): every output (``--out``,
``--checkpoint``, the files a command writes into its folder) that is the same file as one of its
inputs (``--model``, ``--tests``, ``--results``, ``--arm``, the checkpoint, the model's arm, the
arm's committed suite) is refused before any work, under any spelling: the same path, another
spelling of it, a symbolic link, a hard link. The input is left as it was."""
import os
import shutil

import numpy as np
import pytest

from tasks import reaching
from tasks.arms import model_path
from tasks.cli import experiments
from tasks.closed_loop import run_suite
from tasks.results import save_results
from tasks.training import train_arm_model
from tests._helpers import cli_refusal
from xcsf._files import check_output_file, check_output_folder, same_file

NEVER = ["--iterations", str(10 ** 9), "--no-progress"]   # would run for days if the check came after
SAME = "is the same file as"


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    """A model, a tests file, a results file and a copy of the paper's arm, in one folder."""
    folder = tmp_path_factory.mktemp("inputs")
    train_arm_model(300, seed=0).save(folder / "model.npz")
    tests = reaching.random_tests(3, 0.3, np.random.default_rng(0))
    reaching.save_tests(tests, folder / "tests.json")
    summary, records = run_suite(None, "oracle", tests)
    save_results(folder / "results.json", summary, records)
    shutil.copy(model_path("planar_arm.xml"), folder / "arm.xml")
    return folder


def spellings(tmp_path, target):
    """``target`` under every spelling: itself, another path to it, a symbolic link, a hard link."""
    other = tmp_path / "sub"
    other.mkdir(exist_ok=True)
    link, hard = tmp_path / f"link-{target.name}", tmp_path / f"hard-{target.name}"
    link.symlink_to(target)
    os.link(target, hard)
    return {"same": str(target), "spelled": str(other / ".." / target.relative_to(tmp_path)),
            "symlink": str(link), "hardlink": str(hard)}


def _work_began(*args, **kwargs):
    raise AssertionError("the work began before the refusal")


@pytest.fixture
def work(tmp_path, files, monkeypatch):
    """The fixture's files copied into this test's folder (so that a failed refusal harms no other test),
    and the commands' work replaced by an error: a refusal must come before it."""
    for f in files.iterdir():
        shutil.copy(f, tmp_path / f.name)
    from tasks import closed_loop, training
    from tasks.experiments import adapt_runs, arm_runs

    for module, name in ((training, "train_arm_model"), (closed_loop, "run_suite"), (adapt_runs, "adapt_experiment"),
                         (arm_runs, "figure4"), (arm_runs, "figure56")):
        monkeypatch.setattr(module, name, _work_began)
    return tmp_path


def refused(capsys, argv, input_file, *fragments, command=None, prog="xcsf-arm"):
    before = input_file.read_bytes()
    line = cli_refusal(capsys, argv, *fragments, command=command, prog=prog)
    assert input_file.read_bytes() == before  # the input is as it was
    return line


@pytest.mark.parametrize("how", ["same", "spelled", "symlink", "hardlink"])
def test_reach_never_writes_over_its_model_tests_or_arm(capsys, work, how):
    model, tests, arm = work / "model.npz", work / "tests.json", work / "arm.xml"
    out = spellings(work, model)[how]
    line = refused(capsys, ["reach", "--model", str(model), "--method", "pinv", "--out", out], model,
                   SAME, "--model", "never writes over its inputs")
    assert {"symlink": "symbolic link", "hardlink": "hard link", "spelled": "another spelling"}.get(how, "") in line
    out = spellings(work, tests)[how]
    refused(capsys, ["reach", "--method", "oracle", "--tests", str(tests), "--out", out], tests, SAME, "--tests")
    out = spellings(work, arm)[how]
    refused(capsys, ["reach", "--method", "oracle", "--arm", str(arm), "--out", out], arm, SAME, "--arm")


def test_reach_never_writes_over_the_models_arm_or_the_arms_suite(capsys, work):
    suite = reaching.suite_file(model_path("arm_4dof.xml"))
    refused(capsys, ["reach", "--method", "oracle", "--arm", "arm_4dof", "--out", str(suite)], suite, SAME,
            "the arm's suite")
    paper = model_path("planar_arm.xml")   # the model's arm: the paper's, not given on the command line
    refused(capsys, ["reach", "--model", str(work / "model.npz"), "--method", "pinv", "--out", str(paper)], paper,
            SAME, "the arm's file")
    # two refusals at once: the model is not there, and the output is the tests file
    refused(capsys, ["reach", "--model", str(work / "nope.npz"), "--method", "pinv", "--tests",
                     str(work / "tests.json"), "--out", str(work / "tests.json")], work / "tests.json",
            "does not exist", f"{SAME} --tests")


@pytest.mark.parametrize("how", ["same", "symlink", "hardlink"])
def test_train_never_writes_over_its_arm_or_its_checkpoint(capsys, work, how):
    arm = work / "arm.xml"
    out = spellings(work, arm)[how]
    refused(capsys, ["train", *NEVER, "--arm", str(arm), "--out", out], arm, SAME, "--arm")
    refused(capsys, ["train", *NEVER, "--arm", str(arm), "--out", str(work / "m.npz"), "--checkpoint", out], arm,
            SAME, "--checkpoint", "--arm")
    ckpt = work / "model.npz"   # an existing file as the checkpoint, the model written over it
    out = spellings(work, ckpt)[how] if how != "same" else str(ckpt)
    refused(capsys, ["train", *NEVER, "--out", out, "--checkpoint", str(ckpt)], ckpt, SAME, "--checkpoint")


def test_train_refuses_one_path_for_model_and_checkpoint_before_either_exists(capsys, tmp_path, work):
    cli_refusal(capsys, ["train", *NEVER, "--out", str(tmp_path / "c.npz"), "--checkpoint",
                         str(tmp_path / "sub" / ".." / "c.npz")], SAME, "--checkpoint")
    assert not (tmp_path / "c.npz").exists()


def test_compare_and_the_pictures_never_write_over_their_model(capsys, work):
    model = work / "model.npz"
    link = spellings(work, model)["symlink"]
    refused(capsys, ["compare", "--model", str(model), "--out", link], model, SAME, "--model")
    refused(capsys, ["conditions", "--model", str(work / "model.npz"), str(model), "--out", link], model, SAME)
    refused(capsys, ["jacobians", "--model", str(model), "--out", str(model)], model, SAME, "--model")


def test_render_never_writes_its_files_over_its_inputs(capsys, work):
    """``render --out DIR`` writes DIR/results.json, DIR/test_NN.mp4, ...: none may be an input."""
    tests = work / "tests.json"
    folder = work / "videos"
    folder.mkdir()
    os.link(tests, folder / "results.json")
    refused(capsys, ["render", "--method", "oracle", "--tests", str(tests), "--out", str(folder)], tests,
            "would write", "results.json", "over --tests", "hard link")
    (folder / "test_00.mp4").symlink_to(work / "model.npz")
    refused(capsys, ["render", "--model", str(work / "model.npz"), "--method", "pinv", "--test", "0", "--out",
                     str(folder)], work / "model.npz", "test_00.mp4", "--model")


def test_the_experiments_never_write_over_their_inputs(capsys, work):
    model, results = work / "model.npz", work / "results.json"
    refused(capsys, ["figure7", "--model", str(model), "--method", "pinv", "--out", str(model)], model, SAME,
            command=experiments.main, prog="xcsf-experiments")
    refused(capsys, ["figure7", "--results", str(results), "--out", spellings(work, results)["hardlink"]], results,
            SAME, "--results", command=experiments.main, prog="xcsf-experiments")
    folder = work / "fig4"
    folder.mkdir()
    shutil.move(work / "arm.xml", folder / "fig4.png")   # an arm file where the figure goes
    refused(capsys, ["figure4", "--runs", "1", "--arm", str(folder / "fig4.png"), "--out", str(folder)],
            folder / "fig4.png", "would write", "--arm", command=experiments.main, prog="xcsf-experiments")


def test_adapt_and_demo_never_write_over_their_inputs(capsys, work):
    folder = work / "adapt"
    folder.mkdir()
    shutil.copy(work / "model.npz", folder / "adapted_seed0.npz")   # a chained run's model as the input
    refused(capsys, ["adapt", "--change", "limb:2:+20%", "--seeds", "1", "--model", str(folder / "adapted_seed0.npz"),
                     "--out", str(folder)], folder / "adapted_seed0.npz", "would write", "--model")
    shutil.copy(work / "arm.xml", folder / "changed_arm.xml")      # the changed arm as the arm to change
    refused(capsys, ["adapt", "--change", "limb:2:+20%", "--arm", str(folder / "changed_arm.xml"), "--out",
                     str(folder)], folder / "changed_arm.xml", "changed_arm.xml", "--arm")
    demo = work / "demo"
    demo.mkdir()
    shutil.copy(work / "arm.xml", demo / "model.npz")
    refused(capsys, ["demo", "--arm", str(demo / "model.npz"), "--out-dir", str(demo)], demo / "model.npz",
            "would write", "--arm")


def test_same_file_compares_inodes_where_files_exist_and_paths_where_not(tmp_path):
    a = tmp_path / "a"
    a.write_text("x")
    b = tmp_path / "b"
    b.write_text("x")
    assert same_file(a, a) and not same_file(a, b)
    assert same_file(tmp_path / "new", tmp_path / "d" / ".." / "new")     # neither exists: the resolved paths
    assert not same_file(a, tmp_path / "new")
    with pytest.raises(ValueError, match="same file as --model"):
        check_output_file(a, "--out", inputs=[("--model", b), ("--model", a)])
    check_output_file(b, "--out", inputs=[("--model", a), ("--tests", None)])   # another file: fine
    with pytest.raises(ValueError, match=r"would write .*results.json over --tests"):
        check_output_folder(tmp_path, writes=("*.json", "results.json"),
                            inputs=[("--tests", _renamed(a, tmp_path / "results.json"))])


def _renamed(src, dst):
    os.replace(src, dst)
    return dst
