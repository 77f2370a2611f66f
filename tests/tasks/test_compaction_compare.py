"""The comparison of compaction kinds: runs branched at the switch equal runs of each kind alone,
and the table reports what the runs recorded."""
import dataclasses

import numpy as np
import pytest

from tasks.cli.experiments import main
from tasks.experiments import compaction_compare as cc
from tasks.experiments.arm_runs import fig4_specs, run_fig4
from tasks.experiments.function_runs import RunSpec, run_branches, run_one

KINDS = ["closest", "matching", "nearest-ga"]


def tiny(**kw):
    base = dict(function="f2", k=3, m=1, a=2.0, n_max=150, iterations=2000, compaction_iteration=1500,
                eval_every=500, n_test=200, seed=1)
    return RunSpec(**{**base, **kw})


def test_branched_function_runs_equal_each_kind_run_alone():
    spec = tiny()
    for kind, rec in zip(KINDS, run_branches(spec, KINDS)):
        alone = run_one(dataclasses.replace(spec, params={"compaction": kind}))
        assert rec["name"] == alone["name"]
        assert rec["curves"] == alone["curves"] and rec["final"] == alone["final"]
        assert rec["compaction"] == alone["compaction"]
    errors = {r["compaction"]["error_after"] for r in run_branches(spec, KINDS)}
    assert len(errors) == len(KINDS)        # the kinds do differ after the switch


def test_a_switch_off_the_evaluation_points_runs_each_kind_from_the_start():
    spec = tiny(compaction_iteration=1400)
    got = run_branches(spec, ["closest", "matching"])
    assert got[1]["curves"] == run_one(dataclasses.replace(spec, params={"compaction": "matching"}))["curves"]


def test_branched_arm_runs_equal_figure4_runs_of_each_kind():
    item = cc.arm_items(["closest", "nearest-ga"], seeds=[0], configs=((1500, 1000),), n_max=120)[0]
    for run in cc.run_arm_branches(item):
        spec = fig4_specs(1, ((1500, 1000),), (0.1,), n_max=120, xcsf_kwargs={"compaction": run["variant"]})[0]
        alone = run_fig4(spec)
        assert run["curve"] == alone["curve"] and run["final"] == alone["final"]
        assert run["curve"]["unmatched"][-1] is not None


def test_rows_average_the_runs_and_count_where_the_error_held(tmp_path):
    items = cc.function_items(["closest", "matching"], configs=[("f2", 1, 2.0)], seeds=[0, 1], n_max=150,
                              iterations=2000, compaction_iteration=1500, eval_every=500, n_test=200)
    results = cc.run_items(items, tmp_path, jobs=1)
    rows = cc.function_rows(results)
    assert [(r["configuration"], r["compaction"], r["runs"]) for r in rows] == [
        ("f2 m=1 a=2", "closest", 2), ("f2 m=1 a=2", "matching", 2)]
    recs = [rec for res in results for rec in res["records"] if rec["spec"]["params"]["compaction"] == "matching"]
    after = [r["compaction"]["error_after"] for r in recs]
    before = [r["compaction"]["error_before"] for r in recs]
    assert rows[1]["error_final"] == pytest.approx(np.mean(after))
    assert rows[1]["holds"] == sum(a <= b for a, b in zip(after, before))
    assert rows[1]["reduction_of_n"] == pytest.approx(1 - np.mean([r["final"]["macro"] for r in recs]) / 150)
    again = cc.run_items(items, tmp_path, jobs=1)          # resumes: loaded, not rerun
    assert again == results
    assert "| f2 m=1 a=2 | matching | 2 |" in cc.format_table(rows)


def test_compaction_command_refuses_unknown_kinds(capsys):
    assert main(["compaction", "--compaction", "closest,lazy"]) == 2
    assert "lazy" in capsys.readouterr().err


def test_exported_runs_are_taken_by_a_figure2_sweep_as_its_own(tmp_path, monkeypatch):
    from tasks.experiments import function_runs as fr

    items = cc.function_items(["matching", "closest"], configs=[("f2", 1, 2.0)], seeds=[0], n_max=150,
                              iterations=2000, compaction_iteration=1500, eval_every=500, n_test=200)
    results = cc.run_items(items, tmp_path / "cmp", jobs=1)
    assert cc.export_runs(results, tmp_path / "runs") == 2
    assert cc.export_runs(results, tmp_path / "runs") == 0          # already there: left as it is
    spec = RunSpec(function="f2", k=3, m=1, a=2.0, b=1.0, n_max=150, iterations=2000, compaction_iteration=1500,
                   eval_every=500, n_test=200, seed=0, params={"compaction": "matching"})

    def must_not_run(spec):
        raise AssertionError("the exported run was recomputed")
    monkeypatch.setattr(fr, "run_one", must_not_run)
    got = fr.run_sweep([spec], tmp_path / "runs", backend="serial", progress=False)
    want = [r for r in results[0]["records"] if r["spec"]["params"]["compaction"] == "matching"]
    assert got == want
