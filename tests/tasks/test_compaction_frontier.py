"""scripts/compaction_frontier.py: each setting compacts from a copy of one run to the switch, and
that copy is the run of that kind alone (the knobs then change what it learns)."""
import dataclasses
import importlib.util
from pathlib import Path

from tasks.experiments.function_runs import RunSpec, run_one

SCRIPT = Path(__file__).resolve().parents[2] / "scripts" / "compaction_frontier.py"
spec_ = importlib.util.spec_from_file_location("compaction_frontier", SCRIPT)
frontier = importlib.util.module_from_spec(spec_)
spec_.loader.exec_module(frontier)


def test_a_setting_without_knobs_is_the_run_of_its_kind_alone():
    spec = RunSpec(function="f2", k=3, m=1, a=2.0, n_max=150, iterations=2000, compaction_iteration=1500,
                   eval_every=500, n_test=200, seed=1)
    state, test = frontier.to_switch(spec)
    for kind in ("matching", "accurate-ga"):
        got = frontier.compact(spec, state, test, kind, {}, every=500)
        alone = run_one(dataclasses.replace(spec, params={"compaction": kind}))
        assert got["error_final"] == alone["compaction"]["error_after"]
        assert got["macro_final"] == alone["compaction"]["macro_after"]
        assert got["error_switch"] == alone["compaction"]["error_before"]
    tighter = frontier.compact(spec, state, test, "matching", {"eps0": 0.001, "n_closest": 5}, every=500)
    assert tighter["error_final"] != frontier.compact(spec, state, test, "matching", {}, every=500)["error_final"]
    assert state["model"].eps0 == 0.01 and state["model"].n_closest == 20      # the switch's state is left as it was
