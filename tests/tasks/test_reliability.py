"""Reliability (issue 6) across the layers: arm trainings and the command line that checkpoint,
die by SIGKILL and resume bit for bit, a sweep worker that dies, reaching outcomes at the joint
limits, dm_control's own environment checks and wrappers. (The learner's own reliability tests are
in ``tests/xcsf/test_reliability.py``; logging, type hints and the API page in
``tests/test_public_api.py``.)"""
from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

from tests import _ckpt_child as child
from tests._feeds import FakeFeed
from tests._helpers import ENV, ROOT, SIGKILLED, assert_same_model, kill, run_child, wait_for
from xcsf import XCSF
from xcsf.checkpoint import CheckpointMismatch, load_checkpoint


# ================================================================================ checkpoints
def test_train_arm_model_killed_by_sigkill_resumes_bit_identical(tmp_path):
    ck = tmp_path / "arm.ckpt.npz"
    p = run_child("arm", ck, 4000)            # checkpoints at 1000, 2000, 3000; killed at 4000
    assert p.returncode == SIGKILLED, p.stderr
    assert load_checkpoint(ck).state["position"] == 3000
    seen, resumed_at = [], []
    from tasks.training import train_arm_model
    resumed = train_arm_model(child.ARM["n_iter"], child.ARM["seed"], n_max=child.ARM["n_max"],
                              callback=lambda m, it, e: seen.append(it), callback_every=1000,
                              checkpoint=ck, checkpoint_every=1000, resume=True,
                              on_resume=resumed_at.append)
    assert resumed_at == [3000] and seen == [4000, 5000, 6000]
    full = child.arm(None, with_callback=False)
    assert_same_model(resumed.xcsf, full.xcsf, errors=False)
    assert resumed.joint_scale_deg == full.joint_scale_deg and resumed.info == full.info


def test_cli_train_killed_by_sigkill_resumes_bit_identical(tmp_path, capsys):
    from tasks.cli.main import main
    from tasks.learned.forward import ArmForwardModel
    from tasks.training import train_arm_model

    ck, out = tmp_path / "ck" / "train.ckpt.npz", tmp_path / "m.npz"
    argv = ["train", "--iterations", "5000", "--seed", "3", "--n-max", "100", "--no-progress",
            "--out", str(out), "--checkpoint", str(ck), "--checkpoint-every", "1000"]
    proc = subprocess.Popen([sys.executable, "-m", "tasks.cli.main", *argv], cwd=ROOT, env=ENV,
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
    assert "is the same file as --checkpoint" in capsys.readouterr().err
    assert main(["train", "--iterations", "10", "--out", str(out), "--checkpoint", str(tmp_path)]) != 0
    assert "folder" in capsys.readouterr().err


def test_arm_checkpoints_refuse_other_runs_and_bad_arguments(tmp_path):
    x, y, c = child.fit_data()
    ck = tmp_path / "ck.npz"
    XCSF(n_max=60, random_state=5).fit(x, y, context=c, n_iter=800, checkpoint=ck, checkpoint_every=300)
    # checkpoints of the arm trainer check their configuration (an XCSF.fit one is not an arm one)
    from tasks.training import train_arm_model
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


def test_a_finished_run_whose_callbacks_did_not_divide_it_resumes_as_done(tmp_path):
    """250 iterations with a callback every 100: the last one (at 250) takes the 50 errors since 200,
    so the final checkpoint holds none pending. The same call with ``resume=True`` finds the run done:
    the very model, no iteration or callback more (a reader that expects 250 % 100 = 50 pending errors
    refuses it as inconsistent)."""
    from tasks.training import train_arm_model

    ck = tmp_path / "arm.ckpt.npz"
    seen = []
    run = dict(n_max=30, callback=lambda m, it, e: seen.append((it, len(e))), callback_every=100,
               checkpoint=ck, checkpoint_every=100)
    first = train_arm_model(250, 1, **run)
    assert seen == [(100, 100), (200, 100), (250, 50)]
    assert load_checkpoint(ck).state["position"] == 250 and load_checkpoint(ck).arrays["pending_errors"].size == 0
    seen.clear()
    again = train_arm_model(250, 1, resume=True, **run)
    assert seen == [] and again.n_iter == 250
    assert_same_model(again.xcsf, first.xcsf, errors=False)


# ================================================================================ sweeps
def test_pool_reruns_only_the_runs_of_the_dead_worker(tmp_path):
    from tasks.experiments.sweep import WorkerDied, run_in_processes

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
    import tasks.experiments.function_runs as ex
    from tasks.experiments.function_runs import RunSpec, run_one, run_sweep, spec_path

    specs = [RunSpec(function="f1", k=2, m=1, a=1.0, b=1.0, n_max=40, iterations=600,
                     compaction_iteration=None, eval_every=300, n_test=50, seed=s) for s in (0, 1, 2)]
    logs = tmp_path / "log"
    logs.mkdir()
    monkeypatch.setenv("XCSF_TEST_KILL_DIR", str(logs))
    monkeypatch.setattr(ex, "run_one", child.sweep_run_one)
    recs = run_sweep(specs, tmp_path / "out", backend="process", jobs=1, progress=False)
    starts = [ln.split()[1] for ln in (logs / "log.txt").read_text().splitlines()]
    assert starts.count("0") == 1 and starts.count("1") == 2 and starts.count("2") == 1
    monkeypatch.setattr(ex, "run_one", run_one)
    for spec, rec in zip(specs, recs):
        assert spec_path(spec, tmp_path / "out").is_file()
        assert rec["curves"] == run_one(spec)["curves"]   # the rerun is the same run


# ================================================================================ reaching loop
class _WrongShoulderModel(FakeFeed):
    """The true Jacobian with the shoulder column's sign flipped: the controller drives the shoulder
    the wrong way, into its limit."""

    def maps(self, posture_deg):
        from tasks import paper_arm
        J = paper_arm.analytic_jacobian(posture_deg).copy()
        J[:, 0] *= -1
        return J[None], np.ones(1), np.ones(1)


def test_reaching_ends_with_an_outcome_when_steps_would_leave_the_joint_ranges():
    from tasks import paper_arm
    from tasks.closed_loop import run_test
    from tasks.reaching import OUTCOMES, suite_tests

    lo, hi = paper_arm.JOINT_RANGES_DEG.T
    outcomes = []
    for test in suite_tests(0.1)[::9]:
        for method in ("pinv", "transpose", "zero"):
            rec = run_test(_WrongShoulderModel(), test, method, max_steps=300)
            assert rec["outcome"] in OUTCOMES
            postures = np.array(rec["postures"])
            assert np.all(postures >= lo - 1e-6) and np.all(postures <= hi + 1e-6)
            outcomes.append(rec["outcome"])
    assert "stalled" in outcomes      # pushed against a limit, detected, not an exception


def test_reaching_with_a_real_model_without_classifiers_is_no_model(tmp_path):
    from tasks.closed_loop import run_test
    from tasks.reaching import suite_tests
    from tasks.training import train_arm_model

    model = train_arm_model(1, seed=0, n_max=10)
    model.xcsf.population_.meta[:2] = 0            # an empty population
    rec = run_test(model, suite_tests(0.3)[5], "pinv")
    assert rec["outcome"] == "no_model" and rec["steps"] == 0 and not rec["success"]


def test_arm_model_refuses_postures_outside_its_ranges():
    from tasks.closed_loop import run_test
    from tasks.learned.base import MODEL_RANGE_SLACK_DEG
    from tasks.reaching import ReachTest
    from tasks.training import train_arm_model

    model = train_arm_model(300, seed=0, n_max=30)
    for posture, words in [([151.0, 10, 10], "shoulder angle 151"), ([0, -0.5, 10], "elbow"),
                           ([0, 10, 150.02], "wrist"), ([np.nan, 1, 1], "NaN"), ([1, 2], "3 joint angles"),
                           ("abc", "joint angles")]:
        with pytest.raises(ValueError, match=words):
            model.jacobians(posture)
    model.jacobians([150.0 + MODEL_RANGE_SLACK_DEG / 2, 0.0, -10.0])     # round-off at the ends is fine
    with pytest.raises(ValueError, match="outside the model's range"):
        model.predict_hand_change([[0, 0, 0], [200, 0, 0]], np.zeros((2, 3)))
    with pytest.raises(ValueError, match="joint changes per posture"):
        model.predict_hand_change([[0, 0, 0]], np.zeros((2, 3)))
    assert model.predict_hand_change([[0, 10, 0]], [[0.1, 0, 0]]).shape == (1, 2)
    with pytest.raises(ValueError, match="shoulder angle 200"):
        run_test(model, ReachTest(start=[200.0, 0.0, 0.0], goal=[1.0, 1.0]), "pinv")


# ================================================================================ dm_control
from absl.testing import absltest  # noqa: E402
from dm_env import test_utils  # noqa: E402


class TestReachEnvironmentContract(test_utils.EnvironmentTestMixin, absltest.TestCase):
    """dm_env's own interface checks on the reaching environment inside dm_control's action-noise
    wrapper; the action sequence runs through two episode ends (step budget 25)."""

    def make_object_under_test(self):
        from dm_control.suite.wrappers import action_noise

        from tasks import reaching
        return action_noise.Wrapper(reaching.environment(test=3, max_steps=25), scale=0.05)

    def make_action_sequence(self):
        rng = np.random.default_rng(0)
        for _ in range(60):
            yield rng.uniform(-1.8, 1.8, 3)


def test_dm_control_loop_with_action_scale_wrapper_reaches_the_goal():
    from dm_control.suite.wrappers import action_scale

    from tasks import reaching
    env = action_scale.Wrapper(reaching.environment(test=40), minimum=-1.0, maximum=1.0)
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
    env = reaching.environment(test=0)
    env.reset()
    for bad in ([np.nan, 0, 0], [1.0, 2.0], "left"):
        with pytest.raises(ValueError, match="action"):
            env.step(bad)
