"""The paper's defaults keep their bits: every controller's commands on the few hundred inputs of
``reference_commands.npz`` (written by ``make_reference_commands.py`` before ``secondary=`` and
``locked_joints=`` existed) must be what they were, to the last bit, single calls, ``raw_command``
and batched ``commands``, on the paper's 2x3 maps. On other shapes the commands agree to rounding
(1e-10 relative), not to the bit: the fixture was written when their solves went through LAPACK
(the pseudo-inverse's still do, and numpy's BLAS and LAPACK kernels depend on the CPU: the
fixture's commands, written on another machine, differ by up to 2e-11 relative on an AMD EPYC);
the zero-joint method there now solves by Cramer's rule (``_kernels.zero_joint_nd``) and the
transpose method sums the series by binary doubling in the Gram space (``_kernels.transpose_nd``:
u = W^T v, the same series in another order of operations)."""
import json

import numpy as np
import pytest

from tests.control.make_reference_commands import FIXTURE, run


@pytest.fixture(scope="module")
def reference():
    with np.load(FIXTURE) as f:
        data = {k: f[k] for k in f.files}
    settings = [(m, kw) for m, kw in json.loads(str(data["settings"]))]
    inputs = {k[3:]: v for k, v in data.items() if k.startswith("in/")}
    commands = {k[4:]: v for k, v in data.items() if k.startswith("out/")}
    return settings, inputs, commands


DEFAULTS = {"zero": {"locked_joints": ()}, "transpose": {"locked_joints": ()},
            "pinv": {"secondary": "limits", "locked_joints": ()},
            "oracle": {"secondary": "limits", "locked_joints": ()}}


@pytest.mark.parametrize("extra", [None, DEFAULTS], ids=["implicit", "explicit-defaults"])
def test_commands_are_those_of_the_unmodified_code(reference, extra):
    """With no redundancy option given, and with their defaults given explicitly."""
    settings, inputs, want = reference
    got = run(inputs, settings, extra)
    assert sorted(got) == sorted(want)
    assert sum(np.count_nonzero(v) for v in want.values()) > 10000  # the fixture holds real commands
    methods = [m for m, _ in settings]

    def to_rounding(key):  # "{setting}/{M}x{d}x{n}/{what}": commands on shapes other than 2x3
        s, shape, what = key.split("/")
        return not shape.endswith("x2x3") and what != "has_model"

    bad = [k for k in want if not to_rounding(k)
           and not (got[k].dtype == want[k].dtype and np.array_equal(got[k], want[k]))]
    assert not bad, f"{len(bad)} of {len(want)} command arrays changed, e.g. {bad[:5]}"
    close = [k for k in want if to_rounding(k)]
    assert close and len(close) < len(want) / 2 and {methods[int(k.split("/")[0])] for k in close} == set(methods)
    for k in close:
        assert got[k].dtype == want[k].dtype, k
        np.testing.assert_allclose(got[k], want[k], rtol=1e-10, atol=1e-12 * np.abs(want[k]).max(), err_msg=k)
