"""Shared test set-up: no rendering unless a test asks for it; the oracle vectors' location."""
import os
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "disable")

import pytest

# shared/ lies beside the checkout, for developers and for CI alike
ORACLES = Path(__file__).resolve().parents[2] / "shared" / "oracles"


@pytest.fixture(scope="session")
def oracle_dir():
    if not ORACLES.is_dir():
        pytest.skip("shared/oracles is not beside this checkout")
    return ORACLES
