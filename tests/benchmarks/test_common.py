"""benchmarks/_common.py: the one table renderer of the benchmark scripts, and the refusal of a
renamed option."""
import argparse
import sys
from pathlib import Path

import pytest

BENCH = Path(__file__).resolve().parents[2] / "benchmarks"
sys.path.append(str(BENCH))  # after the rest: benchmarks/ has modules named like common words

import _common  # noqa: E402


def test_render_table_aligns_left_then_right_with_a_rule_under_the_header():
    rows = [["name", "N", "it/s"], ["sin2", "6400", "3,066"], ["lin5", "16", "12"]]
    assert _common.render_table(rows, left=1) == "\n".join([
        "name     N   it/s",
        "----  ----  -----",
        "sin2  6400  3,066",
        "lin5    16     12",
    ])
    assert _common.render_table(rows).splitlines()[2] == "sin2  6400  3,066"


def test_render_table_leaves_no_trailing_spaces():
    rows = [["a", "b"], ["long cell", ""]]
    assert _common.render_table(rows, left=2).splitlines() == ["a          b", "---------  -", "long cell"]


def test_a_renamed_option_is_refused_naming_the_new_one(capsys):
    ap = argparse.ArgumentParser(prog="bench")
    ap.add_argument("--compaction")
    _common.renamed_option(ap, "--kind", "--compaction")
    assert ap.parse_args(["--compaction", "closest"]).compaction == "closest"
    for argv in (["--kind"], ["--kind", "closest"]):
        with pytest.raises(SystemExit) as exc:
            ap.parse_args(argv)
        assert exc.value.code == 2
        assert "bench: error: --kind is now --compaction" in capsys.readouterr().err
