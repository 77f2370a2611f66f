"""scripts/hostile_cases.py: its generated arm is the arm it claims to be, and its table says a
crash, an overwritten input and a refusal as such (the full run takes minutes: a command)."""
import importlib.util
from pathlib import Path

SCRIPT = Path(__file__).resolve().parents[2] / "scripts" / "hostile_cases.py"
_spec = importlib.util.spec_from_file_location("hostile_cases", SCRIPT)
hostile = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(hostile)


def test_the_chain_has_the_joints_it_is_asked_for(tmp_path):
    from tasks.arm_spec import ArmSpec

    path = tmp_path / "chain.xml"
    path.write_text(hostile._chain(5))
    spec = ArmSpec.from_mjcf(path)
    assert spec.n_joints == 5 and str(spec.hand) == "site 'hand'"


def test_the_table_says_what_happened():
    crash = {"case": "c", "exit": 139, "signal": "SIGSEGV", "said": "Segmentation fault", "input_kept": None}
    lost = {"case": "c", "exit": 0, "signal": None, "said": "results written to m.npz", "input_kept": False}
    refused = {"case": "c", "exit": 2, "signal": None, "said": "a | b", "input_kept": True}
    assert hostile._cell(crash).startswith("crash (SIGSEGV)")
    assert "**input overwritten**" in hostile._cell(lost)
    assert hostile._cell(refused) == "exit 2: a / b"  # a '|' would break the markdown row
    row = hostile.table([crash], [refused]).splitlines()[2]
    assert row == "| c | crash (SIGSEGV): Segmentation fault | exit 2: a / b |"
    assert len(hostile.CASES) == len({c[0] for c in hostile.CASES})
