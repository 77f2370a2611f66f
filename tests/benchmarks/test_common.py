"""benchmarks/_common.py: the one table renderer of the benchmark scripts, the refusal of a renamed
option, and the timers the profiling scripts patch in."""
import argparse
import sys
import time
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


class _Owner:
    def outer(self, depth):
        time.sleep(0.01)
        return self.outer(depth - 1) if depth else 0


class _Child(_Owner):
    pass


def test_a_call_inside_a_timed_call_of_the_same_part_is_counted_once_and_all_is_undone():
    one = _Owner()
    with _common.Timers(("part", "other")) as t:
        t.wrap(_Owner, "outer", "part")
        t.wrap(_Child, "outer", "part")  # inherited: wrapped on the subclass too, counted once
        t.wrap(_Owner, "missing", "part")  # nothing to time: left alone
        t.wrap(one, "outer", "other")  # one object's method
        _Child().outer(2)
        one.outer(0)
    assert 0.03 <= t.total["part"] < 0.06 and t.calls["part"] == 2  # four sleeps of 10 ms in two calls
    assert 0.01 <= t.total["other"] < 0.03 and t.calls["other"] == 1
    assert "outer" not in vars(_Child) and "outer" not in vars(one) and _Owner.outer.__name__ == "outer"
