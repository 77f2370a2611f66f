"""benchmarks/scaling_breakdown.py: its count of GA events, which the time per event is divided by."""
import sys
from pathlib import Path

import numpy as np

BENCH = Path(__file__).resolve().parents[2] / "benchmarks"
sys.path.append(str(BENCH))  # after the rest: benchmarks/ has modules named like common words

import scaling_breakdown as sb  # noqa: E402

from xcsf import XCSF  # noqa: E402


def _trained(theta_ga):
    x = np.random.default_rng(0).random((3000, 2))
    model = XCSF(n_max=100, random_state=0).fit(x, np.sin(2 * np.pi * x.sum(1)))
    model.params_ = model.params_._replace(theta_ga=theta_ga)
    return model


def test_ga_events_are_counted_per_iteration():
    """No GA at all with an infinite theta_ga; with theta_ga < 0 every match set runs one (the
    population is full and covers the space, so no iteration is left without a match set)."""
    assert sb._ga_events(_trained(float("inf")), np.random.default_rng(1), steps=200) == 0.0
    assert sb._ga_events(_trained(-1.0), np.random.default_rng(1), steps=200) == 1.0


def test_a_run_between_ga_events_counts_the_share():
    """With the default theta_ga, some iterations run the GA and others do not."""
    share = sb._ga_events(_trained(50.0), np.random.default_rng(1), steps=400)
    assert 0.0 < share < 1.0
