"""The closed reaching loop, the suite runner, results files and the experiment runner."""

import io
import json
import os

import numpy as np
import pytest

from tasks import paper_arm
from tasks.closed_loop import run_suite, run_test
from tasks.experiments import arm_runs as ex
from tasks.physics import ArmPhysics, hand_positions, load_physics
from tasks.plant import Plant
from tasks.reaching import OUTCOMES, ReachTest, suite_tests
from tasks.results import format_table, load_results, save_results
from tests._feeds import FakeFeed

RECORD_KEYS = {"index", "start", "goal", "success", "outcome", "steps", "path_efficiency", "final_distance",
               "min_distance", "postures", "hand_path"}


class ExactModel(FakeFeed):
    """A fake learned model whose match set is the true (analytic) Jacobian, split over 3 classifiers."""

    def __init__(self):
        self.calls = 0

    def maps(self, posture_deg):
        self.calls += 1
        J = paper_arm.analytic_jacobian(posture_deg)
        return np.stack([J, J, J]), np.array([1.0, 2.0, 3.0]), np.array([0.2, 0.3, 0.5])


class EmptyModel(FakeFeed):
    def maps(self, posture_deg):
        return np.zeros((0, 2, 3)), np.zeros(0), np.zeros(0)


class FlatModel(FakeFeed):
    """Predicts that no joint moves the hand: every controller's command is zero."""

    def maps(self, posture_deg):
        return np.zeros((1, 2, 3)), np.ones(1), np.ones(1)


@pytest.fixture(scope="module")
def tests03():
    return suite_tests(0.3)


def test_oracle_reaches_all_78_at_border_03(tests03):
    summary, records = run_suite(None, "oracle", tests03)
    assert summary["n_tests"] == 78 and summary["n_success"] == 78
    assert summary["mean_path_efficiency"] >= 0.99
    assert summary["outcomes"]["reached"] == 78
    assert all(r["outcome"] == "reached" for r in records)


@pytest.mark.parametrize("method", ["pinv", "transpose"])
def test_exact_fake_model_reaches_goals(tests03, method):
    model = ExactModel()
    summary, records = run_suite(model, method, tests03)
    assert summary["n_success"] == 78, [r["index"] for r in records if not r["success"]]
    assert summary["mean_path_efficiency"] >= 0.99
    assert model.calls == sum(r["steps"] for r in records)  # one match set per step


def test_zero_method_on_exact_model_reaches_some(tests03):
    summary, _ = run_suite(ExactModel(), "zero", tests03[::6])
    assert summary["n_success"] >= 1


def test_record_fields_and_trajectory(tests03, tmp_path):
    test = tests03[5]
    rec = run_test(ExactModel(), test, "pinv")
    assert set(rec) == RECORD_KEYS
    assert rec["success"] and rec["outcome"] == "reached" and rec["index"] == 5
    assert np.allclose(rec["postures"][0], test.start)
    assert rec["start"] == test.start.tolist() and rec["goal"] == test.goal.tolist()
    assert len(rec["postures"]) == len(rec["hand_path"]) == rec["steps"] + 1
    assert np.allclose(rec["hand_path"][0], hand_positions(test.start[None])[0], atol=1e-7)
    assert np.linalg.norm(np.subtract(rec["hand_path"][-1], test.goal)) <= 0.05
    assert 0.9 < rec["path_efficiency"] <= 1.0
    steps = np.linalg.norm(np.diff(np.array(rec["postures"]), axis=0), axis=1)
    assert np.all(steps <= 1.8 + 1e-5)  # 1.8 degree commands (clipping can only shorten them)

    summary, records = run_suite(ExactModel(), "pinv", tests03[:3])
    path = tmp_path / "res.json"
    save_results(path, summary, records, {"note": "x", "arr": np.arange(2)})
    assert [p.name for p in tmp_path.iterdir()] == ["res.json"]  # no temp file left
    data = json.loads(path.read_text())  # strict JSON
    assert data == load_results(path)
    assert set(data) == {"format", "version", "meta", "summary", "tests"}
    assert data["meta"]["arr"] == [0, 1]
    for key in ("method", "n_tests", "n_success", "success_rate", "mean_path_efficiency", "mean_steps",
                "outcomes", "wall_time_s"):
        assert key in data["summary"]
    assert len(data["tests"]) == 3 and all(set(t) == RECORD_KEYS for t in data["tests"])
    for t, orig in zip(data["tests"], tests03[:3]):
        assert np.allclose(t["postures"][0], orig.start)


def test_outcomes_are_records_not_exceptions(tests03):
    t = tests03[0]
    rec = run_test(EmptyModel(), t, "pinv")
    assert rec["outcome"] == "no_model" and not rec["success"] and rec["steps"] == 0
    assert rec["path_efficiency"] is None and len(rec["postures"]) == 1
    for method in ("zero", "transpose", "pinv"):
        rec = run_test(FlatModel(), t, method)
        assert rec["outcome"] == "stalled" and rec["steps"] == 0
    rec = run_test(ExactModel(), t, "pinv", max_steps=5)
    assert rec["outcome"] == "timeout" and rec["steps"] == 5 and len(rec["postures"]) == 6
    # a start already within the radius: reached without moving
    start = np.array([10.0, 20.0, 30.0])
    near = ReachTest(start, hand_positions(start[None])[0] + [0.01, 0.0])
    rec = run_test(ExactModel(), near, "pinv")
    assert rec["success"] and rec["steps"] == 0 and rec["path_efficiency"] == 1.0
    assert set(OUTCOMES) == {"reached", "timeout", "stalled", "no_model", "unreachable"}


def test_oracle_stalls_at_a_joint_limit():
    # SPEC: from a raised shoulder at border 0.1 the straight line to the all-low goal crosses the
    # unreachable region; the loop ends pressed against a limit, which is detected as 'stalled'
    rec = run_test(None, suite_tests(0.1)[23], "oracle")
    assert rec["outcome"] == "stalled" and rec["steps"] < 1000


def test_dynamic_plant_oracle_reaches(tests03):
    rec = run_test(None, tests03[40], "oracle", plant_mode="dynamic")
    assert rec["success"]


def test_run_suite_table_and_errors(tests03):
    out = io.StringIO()
    summary, records = run_suite(ExactModel(), "pinv", tests03[:4], stream=out, verbose=True, title="T")
    text = out.getvalue()
    assert text.startswith("T\n") and "pinv" in text and "4/4" in text
    assert len([ln for ln in text.splitlines() if "reached" in ln]) >= 5  # 4 rows + summary
    assert "pinv" in format_table([summary])
    with pytest.raises(ValueError, match="needs a forward model"):
        run_suite(None, "pinv", tests03[:1])
    with pytest.raises(ValueError, match="unknown method"):
        run_suite(ExactModel(), "magic", tests03[:1])
    with pytest.raises(TypeError, match="fed by a learned forward model .* or a Feed, got object"):
        run_suite(object(), "pinv", tests03[:1])
    with pytest.raises(ValueError, match="at least one"):
        run_suite(ExactModel(), "pinv", [])


# --------------------------------------------------------------------------------------------------
# experiment runner


def test_fig56_runner_resumes(tmp_path):
    kw = dict(runs=2, iterations=2000, compaction=1500, eval_every=1000, test_borders=(0.3,), methods=("pinv",),
              max_steps=200, progress=False)
    agg, stats = ex.figure56(tmp_path, jobs=2, **kw)
    files = sorted(p for p in tmp_path.glob("fig56-*.json"))
    assert len(files) == 2 and len(stats["computed"]) == 2 and stats["skipped"] == []
    assert (tmp_path / "fig56.json").is_file() and (tmp_path / "fig56.png").stat().st_size > 1000
    assert agg["iterations"] == [1000, 2000] and agg["n_runs"] == 2
    r = agg["results"]["pinv"]["0.3"]
    assert len(r["success_rate"]["mean"]) == 2 and len(r["success_rate"]["std"]) == 2
    mtimes = {p.name: p.stat().st_mtime_ns for p in files}
    files[0].unlink()
    agg2, stats2 = ex.figure56(tmp_path, jobs=1, **kw)
    assert stats2["computed"] == [files[0].name] and stats2["skipped"] == [files[1].name]
    assert files[1].stat().st_mtime_ns == mtimes[files[1].name]
    assert agg2["results"] == agg["results"]  # seeded: the recomputed run is the same run
    # a different configuration does not reuse these files
    _, stats3 = ex.figure56(tmp_path, jobs=1, **{**kw, "runs": 1, "max_steps": 150})
    assert len(stats3["computed"]) == 1


def test_fig4_runner_aggregates_and_plots(tmp_path):
    agg, stats = ex.figure4(tmp_path, runs=2, configs=((2000, 1500),), train_borders=(0.0, 0.1), jobs=1,
                            progress=False)
    assert len(stats["computed"]) == 4
    assert len(agg["curves"]) == 2
    for c in agg["curves"]:
        assert c["iterations"] == [1000, 2000] and c["n_runs"] == 2
        assert all(v > 0 for v in c["error"]["mean"]) and len(c["macro"]["std"]) == 2
    assert (tmp_path / "fig4.png").stat().st_size > 1000
    data = json.loads((tmp_path / "fig4.json").read_text())
    assert data["figure"] == 4
    # resume: nothing recomputed
    _, again = ex.figure4(tmp_path, runs=2, configs=((2000, 1500),), train_borders=(0.0, 0.1), jobs=1,
                          progress=False)
    assert again["computed"] == [] and len(again["skipped"]) == 4
    # a corrupt run file is recomputed
    victim = sorted(tmp_path.glob("fig4-*.json"))[0]
    victim.write_text("{")
    _, third = ex.figure4(tmp_path, runs=2, configs=((2000, 1500),), train_borders=(0.0, 0.1), jobs=1,
                          progress=False)
    assert third["computed"] == [victim.name]
    assert not [p for p in os.listdir(tmp_path) if p.endswith(".tmp")]


def test_experiment_specs_refuse_bad_values():
    with pytest.raises(ValueError, match="runs"):
        ex.fig4_specs(runs=0)
    with pytest.raises(ValueError, match="border"):
        ex.fig4_specs(runs=1, train_borders=(0.5,))
    with pytest.raises(ValueError, match="compaction"):
        ex.fig56_specs(runs=1, compaction=-3)
    with pytest.raises(ValueError, match="methods"):
        ex.fig56_specs(runs=1, methods=("nope",))
    names = [s["name"] for s in ex.fig4_specs(runs=2)]
    assert len(set(names)) == len(names) == 8


@pytest.mark.slow
def test_learned_model_reaches_like_the_paper():
    """One 100k-iteration model (train border 0.1, seed 0), test border 0.3, before and after compaction
    (compaction at 100k, then 20k more): SPEC/issue targets for methods (b) and (c)."""
    from tasks.training import continue_training, make_arm_model, sample_rng

    model = make_arm_model(0, 0.1, compaction_iteration=100_000)
    rng = sample_rng(0)
    tests = suite_tests(0.3)
    for stretch, after in ((100_000, False), (20_000, True)):
        continue_training(model, stretch, rng, 0.1)
        assert model.xcsf.compacting_ == after
        s, _ = run_suite(model, "pinv", tests)
        assert s["n_success"] == 78 and s["mean_path_efficiency"] >= 0.97
        if not after:
            s, _ = run_suite(model, "transpose", tests)
            assert s["n_success"] == 78 and s["mean_path_efficiency"] >= 0.93


class ReferencePhysics(ArmPhysics):
    """The kinematic step through the public, checked ``set_posture`` (a full ``mj_forward``)."""

    def _place(self, change_deg):
        ranges = self.joint_ranges_deg()
        self.set_posture(np.clip(self.posture() + change_deg, ranges[:, 0], ranges[:, 1]))


@pytest.fixture(scope="module")
def learned_model():
    from tasks.training import train_arm_model

    return train_arm_model(20_000, seed=0, train_border=0.1)


@pytest.mark.parametrize("method", ["zero", "transpose", "pinv"])
def test_compiled_loop_reproduces_the_numpy_reference_loop(learned_model, method):
    """The fast path (compiled controllers, the plant's direct kinematic step) against the slow one
    (numpy / LAPACK controllers, ``set_posture``): same outcomes and step counts on every test, the
    same trajectories to rounding."""
    from tests.control.reference_control import REFERENCE_CONTROLLERS

    tests = suite_tests(0.1)[::7] + suite_tests(0.3)[::5]
    fast_physics, slow_physics = load_physics(), ReferencePhysics.from_xml_path(str(paper_arm.MODEL_PATH))
    reached = 0
    for t in tests:
        fast = run_test(learned_model, t, method, physics=fast_physics, max_steps=300)
        slow = run_test(learned_model, t, method, physics=slow_physics, max_steps=300,
                     controller=REFERENCE_CONTROLLERS[method]())
        assert (fast["outcome"], fast["steps"]) == (slow["outcome"], slow["steps"]), t.index
        if fast["success"]:  # (a run that times out circling near a limit lets rounding grow)
            reached += 1
            assert np.max(np.abs(np.subtract(fast["postures"], slow["postures"]))) <= 2e-6  # rounded to 1e-6
            assert np.max(np.abs(np.subtract(fast["hand_path"], slow["hand_path"]))) <= 2e-8
            assert fast["path_efficiency"] == pytest.approx(slow["path_efficiency"], abs=1e-12)
    assert reached >= len(tests) // 2


@pytest.mark.parametrize("method", ["zero", "transpose", "pinv"])
def test_batched_engine_gives_the_sequential_records_bit_for_bit(learned_model, method):
    tests = suite_tests(0.1)[::4] + suite_tests(0.3)[::3]
    tests.append(ReachTest(np.array([30.0, 60.0, 40.0]), hand_positions(np.array([[30.0, 60.0, 40.0]]))[0]
                           + [0.01, 0.0], index=99))  # reached before the first step
    for max_steps in (300, 7):  # 7: most tests time out, at different steps from those that reach
        _, seq = run_suite(learned_model, method, tests, max_steps=max_steps, engine="sequential")
        s, lock = run_suite(learned_model, method, tests, max_steps=max_steps, engine="batched")
        assert lock == seq
        assert s["outcomes"]["reached"] >= 1 and lock[-1]["steps"] == 0 and lock[-1]["success"]
    assert {r["outcome"] for r in lock} >= {"reached", "timeout"}


def test_engine_choice_and_errors(learned_model, tests03):
    from tasks.closed_loop import run_batched
    from tasks.feeds import ForwardFeed
    from tasks.reaching import EpisodeRules

    with pytest.raises(ValueError, match="engine"):
        run_suite(learned_model, "pinv", tests03[:1], engine="parallel")
    assert run_suite(None, "oracle", tests03[:1], engine="batched")[0]["n_success"] == 1  # every method batches
    with pytest.raises(ValueError, match="batched.* kinematic plant .*'dynamic'"):
        run_suite(learned_model, "pinv", tests03[:1], plant_mode="dynamic", engine="batched")
    from tests.control._arms import make_controller
    with pytest.raises(ValueError, match="max_steps"):
        run_suite(learned_model, "pinv", tests03[:1], max_steps=-1, engine="batched")
    with pytest.raises(ValueError, match="max_steps"):
        EpisodeRules(0.05, -1)
    with pytest.raises(TypeError, match="ReachTest"):
        run_batched(ForwardFeed(learned_model), [object()], make_controller("pinv"), Plant(), EpisodeRules(0.05))
    # a custom controller (its own _raw) runs test after test, with the same records as its parent's
    from tests.control.reference_control import ReferencePinv
    assert not ReferencePinv(joint_ranges_deg=paper_arm.JOINT_RANGES_DEG).batched and make_controller("pinv").batched


def test_batched_trajectories_longer_than_the_first_buffer(learned_model):
    """Trajectory rows are kept in a buffer that doubles past 256 steps: a long timeout crosses it."""
    tests = [suite_tests(0.1)[i] for i in (0, 5, 15)]  # 42, 369 and (timeout) 600 steps with this model
    _, seq = run_suite(learned_model, "zero", tests, max_steps=600, engine="sequential")
    _, lock = run_suite(learned_model, "zero", tests, max_steps=600, engine="batched")
    assert lock == seq
    assert max(r["steps"] for r in lock) > 512


def _plain_dm_env_loop(model, test, method):
    """One test through nothing but a dm_env loop over ``reaching.load``: the agent reads the
    observation, asks the model (or the env's true Jacobian) for the local models and steps."""
    from tasks import reaching
    from tests.control._arms import make_controller

    env = reaching.environment(test=test)
    controller = make_controller(method)
    ts = env.reset()
    while not ts.last():
        o = ts.observation
        if method == "oracle":
            J, num, fit = env.physics.hand_jacobian()[None], np.ones(1), np.ones(1)
        else:
            J, num, fit = model.jacobians(o["posture"])
        ts = env.step(controller(J, num, fit, o["posture"], o["hand"], o["target"]))
    return env.task.outcome, env.task.steps, np.array(env.task.hands)


@pytest.mark.parametrize("method", ["pinv", "transpose", "zero", "oracle"])
def test_suite_runner_implements_the_dm_env_task(learned_model, method):
    """The 78 tests (border 0.3) and 100 random ones (border 0.1) through a plain dm_env loop and
    through run_suite (its batched engine for the learned methods): the same outcome and step count
    on every test, and the same hand path to the last bit."""
    from tasks.reaching import random_tests

    tests = suite_tests(0.3) + random_tests(100, 0.1, np.random.default_rng(11))
    summary, records = run_suite(learned_model, method, tests)
    assert summary["n_tests"] == 178
    outcomes = {}
    for t, rec in zip(tests, records):
        outcome, steps, hands = _plain_dm_env_loop(learned_model, t, method)
        assert (rec["outcome"], rec["steps"]) == (outcome, steps), t.index
        assert rec["hand_path"] == np.round(hands, 8).tolist(), t.index
        outcomes[outcome] = outcomes.get(outcome, 0) + 1
    assert outcomes.get("reached", 0) >= 170, outcomes


def test_both_engines_apply_the_tasks_rules_to_every_command(learned_model, tests03):
    """The task clips each joint's change to 1.8 degrees whichever engine runs the episode: with a
    controller that asks for 3.6 degrees (its l1 norm spread over the joints) the batched engine
    gives the sequential records, and no step moves a joint by more than 1.8 degrees."""
    tests = tests03[::9]
    kw = {"step_deg": 3.6, "norm": "l1"}
    _, seq = run_suite(learned_model, "pinv", tests, engine="sequential", controller_kwargs=kw, max_steps=200)
    _, bat = run_suite(learned_model, "pinv", tests, engine="batched", controller_kwargs=kw, max_steps=200)
    assert bat == seq
    steps = np.concatenate([np.abs(np.diff(np.array(r["postures"]), axis=0)) for r in bat])
    assert steps.max() <= 1.8 + 1e-6 and steps.max() > 1.7
