"""Shared test set-up: no rendering unless a test asks for it; the oracle vectors' location."""
import os
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "disable")

import pytest

ORACLES = Path(__file__).resolve().parents[2] / "shared" / "oracles"
if not ORACLES.is_dir():   # CI puts shared/ beside the clone
    ORACLES = Path(__file__).resolve().parents[1].parent / "shared" / "oracles"


@pytest.fixture(scope="session")
def oracle_dir():
    if not ORACLES.is_dir():
        pytest.skip("shared/oracles is not beside this checkout")
    return ORACLES
