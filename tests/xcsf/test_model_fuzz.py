"""Thousands of random field edits of a saved model and a checkpoint, each with a valid digest
(``tests/xcsf/_model_fuzz.py``): every edited file is refused by a ``ModelFileError`` that names a
field (or as another run's checkpoint), or loads and works with finite outputs, and no accepted
edit of the transform cache or of the counts changes what the model predicts. The edits run in a
child process, so that a crash fails the test and names the edit instead of ending pytest."""
from __future__ import annotations

import json
import subprocess
import sys

import pytest

from tests._helpers import ENV, ROOT


def fuzz(tmp_path, edits: int, seed: int) -> dict:
    out = tmp_path / "fuzz.json"
    proc = subprocess.run([sys.executable, "-m", "tests.xcsf._model_fuzz", str(edits), str(seed), str(out)],
                          cwd=ROOT, env=ENV, capture_output=True, text=True, timeout=1800)
    last = [line for line in proc.stderr.splitlines() if line.startswith("edit ")][-1:]
    assert proc.returncode == 0, f"the fuzz child ended with {proc.returncode} at {last}: {proc.stderr[-1500:]}"
    summary = json.loads(out.read_text())
    assert summary["failures"] == [], "\n".join(summary["failures"][:20])
    outcomes = summary["outcomes"]
    assert sum(outcomes.values()) == edits
    assert not [k for k in outcomes if not (k.startswith("refused: ") or k in (
        "accepted, no effect", "accepted, predictions changed"))], outcomes
    assert "refused: ?" not in outcomes
    # the edits reach both sides: refusals of many fields, and accepted files of both kinds
    assert len([k for k in outcomes if k.startswith("refused: pop_")]) >= 10, outcomes
    assert summary["accepted_no_effect"] > 0 and summary["accepted_predictions_changed"] > 0
    return summary


def test_two_thousand_edited_files_are_refused_by_name_or_work(tmp_path):
    fuzz(tmp_path, 2000, 26)


@pytest.mark.slow
def test_twenty_thousand_edited_files_are_refused_by_name_or_work(tmp_path):
    fuzz(tmp_path, 20000, 2026)
