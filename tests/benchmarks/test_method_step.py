"""benchmarks/method_step.py: its count of a step's floating-point operations."""
import sys
from pathlib import Path

import pytest

BENCH = Path(__file__).resolve().parents[2] / "benchmarks"
sys.path.append(str(BENCH))  # after the rest: benchmarks/ has modules named like common words

import method_step as ms  # noqa: E402


def test_the_pseudo_inverse_counts_its_svd_only_off_the_papers_closed_forms():
    paper = ms.controller_flops("pinv", 2, 3, 40)
    seven = ms.controller_flops("pinv", 3, 7, 40)
    assert paper == 2 * 40 * 6 + 15 + 10 + 9 + 18 + 40 + 10
    assert seven - 2 * 40 * 21 > ms.svd_flops(3, 7) == 6 * 7 * 9 + 20 * 27
    assert ms.svd_flops(7, 3) == ms.svd_flops(3, 7)
    assert ms.controller_flops("oracle", 2, 3, 1) == ms.controller_flops("pinv", 2, 3, 1)
    for method in ("mink", "plan", "plan-oracle"):
        assert ms.controller_flops(method, 3, 7, 40) is None  # not counted


@pytest.mark.parametrize("method", ["zero", "transpose", "inverse-xcsf"])
def test_the_count_grows_with_the_match_set(method):
    assert ms.controller_flops(method, 3, 4, 80) > ms.controller_flops(method, 3, 4, 40) > 0


def test_mujocos_kinematics_are_estimated_from_the_models_sizes():
    assert ms.kinematics_flops(6, 3, 7, 2) == 88 * 6 + 90 * 3 + 63 * 9
    assert ms.jacobian_flops(6, 3) == 60 * 6 + 50 * 3


def test_the_n_joint_kernels_count_their_closed_forms():
    """The zero-joint method's Cramer's rule (d = 2 as the paper's 2x3 kernel) and the transpose
    method's binary doubling: its count grows with log2 of the iterations, not with them."""
    assert ms.controller_flops("zero", 2, 2, 40) == ms.controller_flops("zero", 2, 3, 40) - 3  # rescale: 3 n + 1
    assert ms.controller_flops("zero", 3, 4, 40) == 40 * 77 + 13
    t100, t255 = (ms.controller_flops("transpose", 3, 4, 40, iterations=i) for i in (100, 255))
    assert t100 < t255 < 1.5 * t100
