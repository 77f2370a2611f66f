"""Big files in flat memory (issue 26, items 5-7, the tasks side): a tests file is read in pieces and
test by test, kept as arrays (``TestList``), and every file that is not a list of tests gets one
line naming the file and the problem; a suite run's results are written as they are made
(``ResultsWriter``), byte for byte the file ``json.dumps`` of the whole document gives, atomically."""
import errno
import io
import json
import os
import tracemalloc
import warnings

import numpy as np
import pytest

from tasks import reaching, tests_file
from tasks.closed_loop import TRAJECTORY_KEYS, run_suite
from tasks.results import ResultsWriter, load_results, save_results
from tasks.training import train_arm_model
from tests._helpers import cli_refusal
from xcsf._files import write_json


@pytest.fixture(scope="module")
def model():
    return train_arm_model(3000, seed=0)


@pytest.fixture(scope="module")
def good():
    return [t.to_json() for t in reaching.random_tests(40, 0.2, np.random.default_rng(4))]


def _write(tmp_path, content, name="t.json"):
    p = tmp_path / name
    p.write_text(content if isinstance(content, str) else json.dumps(content))
    return p


# --------------------------------------------------------------------------------------------------
# tests files: every problem one line naming the file


GOAL = '"goal": [1.0, 2.0]'


@pytest.mark.parametrize("content, words", [
    ('[{"start": [%s, 45, 30], %s}]' % ("1" * 400, GOAL), "test 0: 'start' holds a number too large for a float: "
                                                         "11111111111111111111... (400 characters)"),
    ('[{"start": [%s, 45, 30], %s}]' % ("1" * 5000, GOAL), "(5000 characters)"),
    ('[{"start": [0, 45, 30], "goal": [-1e999, 2.0]}]', "test 0: 'goal' holds a number too large for a float: -1e999"),
    ("[" * 100_000 + "]" * 100_000, "test 0 is nested too deeply"),
    ('[{"start": [0, 45, 30], "goal": [1e308, 2.0]}]', "test 0: goal [1e+308, 2.0] is 1e+308 from the base, beyond "
                                                       "the arm's reach 3.6"),
    ('[{"start": [0, 45, 30], "goal": [%s]}]' % ", ".join(["1.5"] * 20000), "test 0 is longer than 65536 characters"),
    ("", "not valid JSON: Expecting value: line 1 column 1 (char 0)"),
    ('[{"start": [0, 45, 30], %s}' % GOAL, "not valid JSON"),
    ('[{"start": [0, 45, 30], %s}] x' % GOAL,
     "not valid JSON: Extra data after the list of tests: line 1 column 46 (char 45)"),
    ('{"start": [0, 45, 30]}', "expected a non-empty JSON list of tests, got dict"),
    ("[]", "got list (empty)"),
])
def test_a_tests_file_that_is_no_list_of_tests_is_one_line_naming_it(tmp_path, capsys, content, words):
    path = _write(tmp_path, content)
    with warnings.catch_warnings():
        warnings.simplefilter("error")   # no numpy warning leaks (1e308 overflowed a norm)
        with pytest.raises(ValueError) as e:
            reaching.load_tests(path)
    assert str(e.value).startswith(f"{path}: ") and words in str(e.value) and len(str(e.value)) < 300
    cli_refusal(capsys, ["reach", "--method", "oracle", "--tests", str(path), "--out", str(tmp_path / "r.json")],
                str(path), words)


def test_a_tests_file_must_be_a_regular_file(tmp_path, capsys):
    for path, kind in (("/dev/zero", "a character device"), (str(tmp_path), "a folder")):
        cli_refusal(capsys, ["reach", "--method", "oracle", "--tests", path, "--out", str(tmp_path / "r.json")],
                    f"tests file {path} is {kind}, not a regular file")
    os.mkfifo(tmp_path / "pipe")
    with pytest.raises(ValueError, match="is a pipe"):
        reaching.load_tests(tmp_path / "pipe")
    with pytest.raises(FileNotFoundError, match="tests file not found"):
        reaching.load_tests(tmp_path / "nope.json")


def test_syntax_errors_are_placed_as_json_places_them(tmp_path, monkeypatch, good):
    """Where the file breaks, in json's words (line, column, character), whatever the pieces."""
    text = json.dumps(good[:5], indent=1)
    broken = text[:200] + "@" + text[201:]
    with pytest.raises(json.JSONDecodeError) as expected:
        json.loads(broken)
    for piece in (7, 64, tests_file.READ_CHARS):
        monkeypatch.setattr(tests_file, "READ_CHARS", piece)
        with pytest.raises(ValueError) as e:
            reaching.load_tests(_write(tmp_path, broken))
        assert str(e.value).endswith(f"not valid JSON: {expected.value}")


def test_the_first_bad_test_is_named_also_before_a_break(tmp_path, monkeypatch, good):
    entries = [dict(t) for t in good[:12]]
    entries[5] = {**entries[5], "goal": [3.5, 2.0]}                 # beyond reach at test 5
    text = json.dumps(entries)
    cut = text.index('{"start"', len(json.dumps(entries[:9])) - 2)  # test 9 breaks off
    monkeypatch.setattr(tests_file, "LOAD_BLOCK", 4)
    with pytest.raises(ValueError, match=r"test 5: goal .* beyond the arm's reach"):
        reaching.load_tests(_write(tmp_path, text[:cut + 10] + "!!"))


@pytest.mark.parametrize("piece", [5, 97, 1 << 20])
def test_tests_read_in_any_pieces_are_the_tests_of_the_file(tmp_path, monkeypatch, good, piece):
    monkeypatch.setattr(tests_file, "READ_CHARS", piece)
    monkeypatch.setattr(tests_file, "LOAD_BLOCK", 16)
    entries = [dict(t) for t in good]
    del entries[3]["goal_posture"]
    loaded = reaching.load_tests(_write(tmp_path, json.dumps(entries, indent=2)))
    assert isinstance(loaded, reaching.TestList) and len(loaded) == len(entries)
    for i, (t, e) in enumerate(zip(loaded, entries)):
        assert t.index == i and t.start.tolist() == pytest.approx(e["start"], abs=1e-9) and t.goal.tolist() == e["goal"]
        assert (t.goal_posture is None) == ("goal_posture" not in e)
    assert [t.index for t in loaded[-3:]] == [37, 38, 39] and loaded[-1].index == 39
    with pytest.raises(IndexError):
        loaded[40]


@pytest.mark.parametrize("number, past", [("12.5", 0), ("12.5", 1), ("12e3", 0), ("12e3", 1), ("-7.25e-2", 0),
                                          ("-7.25e-2", 1), ("12e-3", 1), ("12e-3", 2)])
@pytest.mark.parametrize("in_list", [True, False])
def test_a_number_cut_by_the_end_of_a_piece_is_read_whole(tmp_path, monkeypatch, good, number, in_list, past):
    """A number may go on past the end of a piece (an object or a list cannot: it ends with its
    bracket). A piece of 64 characters that ends just before the number's '.' or 'e', or ``past``
    characters after it (``12.``, ``12e``, ``12e-``), leaves ``12``, which json would take for an
    int: the number is read on, and the file refused for what json says it holds, a float (as a
    test, or as the whole file)."""
    digits = number.index(next(c for c in number if c in ".e")) + past
    pad = 64 - digits - (1 if in_list else 0)
    text = ("[" if in_list else "") + " " * pad + number + (", " + json.dumps(good[0]) + "]" if in_list else "")
    assert text[:64].rstrip().endswith(number[:digits]) and text[64] == number[digits]  # the first piece ends there
    value = json.loads(text)[0] if in_list else json.loads(text)
    assert isinstance(value, float)
    monkeypatch.setattr(tests_file, "READ_CHARS", 64)
    with pytest.raises(ValueError) as e:
        reaching.load_tests(_write(tmp_path, text))
    words = "test 0: expected an object" if in_list else "expected a non-empty JSON list of tests"
    assert words in str(e.value) and str(e.value).endswith("got 'float'" if in_list else "got float"), str(e.value)


def test_a_tests_file_is_read_in_flat_memory(tmp_path, good):
    """5,000 or 20,000 tests (1.2 or 4.9 MB): the reading holds the tests' arrays (64 bytes a test,
    twice while they are joined) and one block's checks; the document as Python objects cost 1,350
    bytes a test (20 MB more for the larger file)."""
    def peak(n):
        path = tmp_path / f"t{n}.json"
        reaching.save_tests([reaching.ReachTest(**{k: np.array(v) for k, v in good[i % 40].items()}, index=i)
                             for i in range(n)], path)
        tracemalloc.start()
        try:
            assert len(reaching.load_tests(path)) == n
            return tracemalloc.get_traced_memory()[1]
        finally:
            tracemalloc.stop()
    peak(100)   # the caches of a first call (the arm, its kinematics) outside the count
    assert peak(20_000) - peak(5_000) < 4e6


# --------------------------------------------------------------------------------------------------
# results written as they are made


def test_the_streamed_results_file_is_the_whole_documents_json(tmp_path, model, capsys):
    tests = reaching.random_tests(30, 0.2, np.random.default_rng(2))
    summary, records = run_suite(model, "pinv", tests)
    records[3]["final_distance"] = float("nan")      # jsonable's rules hold too (NaN -> null)
    records[4]["steps"] = np.int64(records[4]["steps"])
    meta = {"method": "pinv", "tuple": (1, 2), "path": tmp_path}
    save_results(tmp_path / "streamed.json", summary, records, meta)
    write_json(tmp_path / "whole.json", {"format": "xcsf-arm-reach-results", "version": 1, "meta": meta,
                                         "summary": summary, "tests": records})
    assert (tmp_path / "streamed.json").read_bytes() == (tmp_path / "whole.json").read_bytes()
    save_results("-", summary, records, meta)
    assert capsys.readouterr().out.encode() == (tmp_path / "whole.json").read_bytes()
    assert load_results(tmp_path / "streamed.json")["tests"][3]["final_distance"] is None
    assert sorted(p.name for p in tmp_path.iterdir()) == ["streamed.json", "whole.json"]   # no spool left


def test_a_run_with_a_sink_gives_the_same_summary_and_records(model, capsys):
    tests = reaching.random_tests(25, 0.2, np.random.default_rng(3))
    s1, kept = run_suite(model, "pinv", tests, block=7, stream=None)
    got = []
    s2, none = run_suite(model, "pinv", tests, block=7, sink=got.append, verbose=True, trajectories=False,
                         stream=__import__("sys").stdout)
    assert none == [] and [{k: v for k, v in r.items() if k not in TRAJECTORY_KEYS} for r in kept] == got
    assert {k: v for k, v in s1.items() if k != "wall_time_s"} == {k: v for k, v in s2.items() if k != "wall_time_s"}
    rows = capsys.readouterr().out.splitlines()
    assert sum(1 for line in rows if line.strip().startswith(tuple(str(i) for i in range(25)))) == 25  # --rows


def test_an_interrupted_or_failed_run_leaves_the_old_file(tmp_path, monkeypatch):
    out = tmp_path / "r.json"
    out.write_text("old")
    with pytest.raises(KeyboardInterrupt):
        with ResultsWriter(out, {}) as w:
            w.add({"index": 0})
            assert len([p for p in tmp_path.iterdir() if p.name.endswith(".tmp.spool")]) == 1
            raise KeyboardInterrupt
    assert out.read_text() == "old" and sorted(p.name for p in tmp_path.iterdir()) == ["r.json"]
    w = ResultsWriter(out, {})   # a killed run's spool (its process gone) goes at the next write
    dead = tmp_path / f".r.json.{2 ** 22 + 12345}.abcdefgh.tmp.spool"
    dead.write_text("x")
    w.finish({})
    assert not dead.exists() and json.loads(out.read_text())["tests"] == []

    class Full:
        def write(self, data):
            raise OSError(errno.ENOSPC, "No space left on device")

        def close(self):
            pass
    w = ResultsWriter(out, {})
    w._spool.close()
    w._spool = Full()
    with pytest.raises(OSError, match=r"cannot write .*r\.json: No space left on device; the old file is kept; the run "
                                      r"stopped at test record 0"):
        w.add({"index": 0})
    assert out.exists() and sorted(p.name for p in tmp_path.iterdir()) == ["r.json"]


def test_a_spool_that_cannot_be_flushed_says_so_and_leaves_the_old_file(tmp_path):
    """A full disk fails the spool's buffered writes when they are flushed (at the end, and again
    when the spool is closed): the error that names the file is the one raised."""
    out = tmp_path / "r.json"
    out.write_text("old")

    class Full(io.BytesIO):
        def flush(self):
            raise OSError(errno.ENOSPC, "No space left on device")

        def close(self):
            self.flush()
    w = ResultsWriter(out, {})
    w._spool.close()
    w._spool = Full()
    w.add({"index": 0})
    with pytest.raises(OSError, match=r"cannot write .*r\.json: No space left on device; the old file is kept$"):
        w.finish({})
    assert out.read_text() == "old" and sorted(p.name for p in tmp_path.iterdir()) == ["r.json"]


def test_a_long_run_writes_its_records_in_flat_memory(model, tmp_path):
    """Records are written as they are made: the memory a run holds does not grow with its tests
    (600 or 2,400 tests, blocks of 200: within 2 MB; kept, their records would take about 30 MB more)."""
    tests = reaching.random_tests(2400, 0.2, np.random.default_rng(5))
    run_suite(model, "pinv", tests[:5])   # compilation and caches outside the count

    def peak(n):
        tracemalloc.start()
        try:
            with ResultsWriter(tmp_path / "r.json", {}) as w:
                s, _ = run_suite(model, "pinv", tests[:n], block=200, max_steps=120, sink=w.add)
                w.finish(s)
            return tracemalloc.get_traced_memory()[1]
        finally:
            tracemalloc.stop()
    big = peak(2400)
    assert load_results(tmp_path / "r.json")["summary"]["n_tests"] == 2400
    assert big - peak(600) < 2e6
