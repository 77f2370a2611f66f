"""benchmarks/compaction_functions.py and the literature functions of benchmarks/problems.py: the
formulas at hand-computed points, and a tiny run whose record must be what the model reports."""
import argparse
import json
import math
import os
import sys
from pathlib import Path

import numpy as np
import pytest

BENCH = Path(__file__).resolve().parents[2] / "benchmarks"
sys.path.append(str(BENCH))  # after the rest: benchmarks/ has modules named like common words

import compaction_functions as cf  # noqa: E402
import problems  # noqa: E402

from xcsf import XCSF  # noqa: E402

TINY = dict(n_max=100, iterations=3000, compaction_iteration=2000, seed=3, compaction="matching")


@pytest.mark.parametrize("name, u, y", [
    ("sine_in_sine", (0.0, 0.0), 0.0),
    ("sine_in_sine", (0.125, 0.0), 1.0),          # sin(4 pi / 8)
    ("sine_in_sine", (0.375, 0.0), -1.0),         # sin(3 pi / 2)
    ("sine_in_sine", (0.125, 0.5), 1.0),          # sin(4 pi (1/8 + 1))
    ("sine_in_sine", (0.0, 1.0 / 6.0), 0.0),      # sin(4 pi sin(pi/6)) = sin(2 pi)
    ("crossed_ridge", (0.5, 0.5), 1.25),          # x = (0, 0): 1.25 e^0
    ("crossed_ridge", (1.0, 0.5), 1.0),           # x = (1, 0): exp(-50 * 0)
    ("crossed_ridge", (0.5, 0.0), 1.0),           # x = (0, -1): exp(-10 * 0)
    ("crossed_ridge", (1.0, 1.0), 1.25 * math.exp(-10.0)),
    ("crossed_ridge", (0.75, 0.5), 1.0),          # x = (0.5, 0): max(e^-2.5, 1, 1.25 e^-1.25)
    ("radial_sine", (0.5, 0.5), 1.0),
    ("radial_sine", (1.0, 0.5), math.exp(-2.0)),  # s = 1/4: e^(-16/8) cos(2 pi)
    ("radial_sine", (0.75, 0.75), -math.exp(-1.0)),  # s = 1/8: e^-1 cos(pi)
    ("radial_sine", (0.75, 0.5), 0.0),            # s = 1/16: cos(pi / 2)
])
def test_literature_functions_at_hand_computed_points(name, u, y):
    got = problems.target(name, np.array([u]))
    assert got.shape == (1, 1)
    assert got[0, 0] == pytest.approx(y, abs=1e-12)


def test_literature_functions_are_registered_with_their_shapes():
    assert problems.LITERATURE == ("sine_in_sine", "crossed_ridge", "radial_sine")
    for name in problems.LITERATURE:
        assert problems.dims(name) == (2, 1)
        x_tr, y_tr, x_te, y_te = problems.make_data(name, 50, 0, n_test=20)
        assert x_tr.shape == (50, 2) and y_tr.shape == (50, 1) and y_te.shape == (20, 1)
        np.testing.assert_array_equal(y_tr, problems.target(name, x_tr))


@pytest.mark.parametrize("separated", [False, True])
def test_record_is_what_the_model_reports(separated):
    rec, model = cf.run_ours("crossed_ridge", separated, return_model=True, **TINY)
    x_tr, y_tr, x_te, y_te = problems.make_data("crossed_ridge", TINY["iterations"], TINY["seed"])
    ctx = {"context": x_te} if separated else {}
    final = rec["final"]
    assert rec["system"] == ("ours-separated" if separated else "ours-classic")
    assert final["iterations"] == TINY["iterations"] == model.n_iter_
    assert final["compacting"] and model.compacting_
    assert final["macro"] == model.n_macro_ > 0 and final["micro"] == model.n_micro_
    assert final["test_mae"] == problems.mean_abs_error(model.predict(x_te, **ctx), y_te)
    assert final["unmatched"] == float(np.mean(model.match_counts(x_te) == 0))
    # the switch: a fresh model of the same seed fitted up to C, not compacting yet
    c = TINY["compaction_iteration"]
    before = XCSF(n_max=TINY["n_max"], eps0=cf.EPS0, compaction_iteration=c,
                  compaction=TINY["compaction"], random_state=TINY["seed"])
    before.fit(x_tr[:c], y_tr[:c], n_iter=c, **({"context": x_tr[:c]} if separated else {}))
    sw = rec["at_switch"]
    assert sw["iterations"] == c and not sw["compacting"] and not before.compacting_
    assert sw["macro"] == before.n_macro_ and sw["micro"] == before.n_micro_ == TINY["n_max"]
    assert sw["test_mae"] == problems.mean_abs_error(before.predict(x_te, **ctx), y_te)
    assert sw["macro"] != final["macro"]  # compaction did something in 1000 iterations


@pytest.mark.parametrize("argv, message", [
    (["--functions", "sine"], "unknown function(s) sine"),
    (["--iterations", "1000", "--compaction-iteration", "1000"], "--compaction-iteration 1000 must lie in 1 .. "),
    (["--iterations", "1000", "--compaction-iteration", "0"], "--compaction-iteration 0 must lie in 1 .. "),
    (["--compaction", "tidy"], "unknown compaction kind 'tidy'"),
    # the old spellings: --kind was the kind, --compaction the iteration
    (["--kind", "matching"], "--kind is now --compaction"),
    (["--compaction", "150000"], "the iteration at which it starts is --compaction-iteration 150000"),
])
def test_bad_command_lines_are_refused(argv, message, capsys):
    with pytest.raises(SystemExit) as exc:
        cf.main(argv)
    assert exc.value.code == 2
    assert message in capsys.readouterr().err


def test_driver_writes_json_and_table_and_a_rerun_reuses_them(tmp_path, capsys):
    out = tmp_path / "cf.json"
    systems = ["ours-classic"] + (["peer"] if os.access(cf.PEER_PY, os.X_OK) else [])
    argv = ["--iterations", "3000", "--compaction-iteration", "2000", "--n-max", "100", "--functions",
            "radial_sine", "--systems", *systems, "--out", str(out)]
    assert cf.main(argv) == 0
    data = json.loads(out.read_text())
    assert [r["system"] for r in data["rows"]] == systems
    for r in data["rows"]:
        assert r["at_switch"]["iterations"] == 2000 and r["final"]["iterations"] == 3000
        assert 0.0 <= r["final"]["unmatched"] <= 1.0 and r["final"]["micro"] <= 100
    assert len(data["summary"]) == len(systems)
    assert "| radial_sine | ours-classic (matching) | 1 |" in (tmp_path / "cf.md").read_text()
    capsys.readouterr()
    assert cf.main(argv) == 0  # same settings: every run comes from the file
    assert capsys.readouterr().err.count("(from --out)") == len(systems)
    assert json.loads(out.read_text())["rows"] == data["rows"]


def test_peer_record_when_the_peer_venv_is_there():
    if not os.access(cf.PEER_PY, os.X_OK):
        pytest.skip("benchmarks/.peer-venv missing (bash benchmarks/setup_peer.sh)")
    args = argparse.Namespace(n_max=100, iterations=3000, compaction_iteration=2000, compaction="matching",
                              timeout=120.0)
    rec = cf.run_one("peer", "sine_in_sine", args, 0)
    assert "error" not in rec, rec.get("error")
    assert rec["function"] == "sine_in_sine" and rec["kind"] == "COMPACTION=true"
    assert rec["at_switch"]["iterations"] == 2000 and rec["final"]["iterations"] == 3000
    assert rec["final"]["micro"] == 100
