"""scripts/mutate.py: every mutant applies to today's tree (its fragment once in its file, its tests
there), so that a move of code shows here, not as a NOT APPLIED row of a long mutation run."""
import importlib.util
from pathlib import Path

import pytest

SCRIPT = Path(__file__).resolve().parents[2] / "scripts" / "mutate.py"
_spec = importlib.util.spec_from_file_location("mutate", SCRIPT)
mutate = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(mutate)


@pytest.mark.parametrize("mutant", mutate.MUTANTS, ids=[m[0] for m in mutate.MUTANTS])
def test_every_mutant_applies_to_the_tree(mutant):
    assert mutate.problem(mutant) is None
    _, _, old, new, what, tests = mutant
    assert new != old and what and tests


def test_mutant_ids_are_unique():
    ids = [m[0] for m in mutate.MUTANTS]
    assert len(ids) == len(set(ids))


def test_a_fragment_that_moved_is_reported(tmp_path):
    (tmp_path / "a.py").write_text("x = 1\nx = 1\n")
    (tmp_path / "tests").mkdir()
    assert mutate.problem(("M0", "a.py", "x = 1", "x = 2", "bug", ["tests"]), tmp_path) == \
        "NOT APPLIED (fragment found 2 times)"
    assert mutate.problem(("M0", "b.py", "x = 1", "x = 2", "bug", ["tests"]), tmp_path) == \
        "NOT APPLIED (b.py is not there)"
    assert mutate.problem(("M0", "a.py", "x = 1\nx", "x = 2", "bug", ["tests/t.py"]), tmp_path) == \
        "NOT APPLIED (no tests/t.py)"
