"""control's methods: one factory signature, ``factory(context, model, **options)``; what each
controller takes of the arm comes from the one ``ArmContext``; no paper-arm defaults in control."""
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from control import LocalInverse, OracleInverse, PseudoInverse
from control.context import ArmContext
from control.methods import METHODS
from tests.control._arms import PAPER_RANGES, context

ROOT = Path(__file__).resolve().parents[2]
FIVE = np.array([[-90.0, 90.0], [-10.0, 120.0], [0.0, 150.0], [-45.0, 45.0], [-30.0, 100.0]])


@pytest.mark.parametrize("name", list(METHODS))
def test_every_method_is_built_from_the_arm_context_alone(name):
    ctx = context(FIVE, locked_joints=(3,), hand_dims=2, damping=0.2)
    if name == "inverse-xcsf":  # the learned inverse maps move every joint: no locks
        ctx = context(FIVE, hand_dims=2, damping=0.2)
    ctl = METHODS[name].build(ctx)
    assert ctl.locked_joints == ctx.locked_joints
    if hasattr(ctl, "joint_ranges_deg"):  # the controllers with a null space: the arm's ranges
        np.testing.assert_array_equal(ctl.joint_ranges_deg, FIVE)
    if name in ("pinv", "oracle"):  # the damping the arm's file asks for, unless an option says otherwise
        assert ctl.damping == 0.2 and METHODS[name].build(ctx, damping=0.3).damping == 0.3


def test_without_a_file_damping_each_method_keeps_its_own():
    assert METHODS["pinv"].build(context()).damping == 0.05 and METHODS["oracle"].build(context()).damping == 0.01


def test_an_option_a_method_does_not_take_is_refused_with_the_ones_it_does():
    with pytest.raises(ValueError, match=r"method 'zero' takes no option 'damping'; its options: step_deg, norm"):
        METHODS["zero"].build(context(), damping=0.1)
    with pytest.raises(TypeError, match="ArmContext"):
        METHODS["pinv"].build({"ranges": PAPER_RANGES})


def test_control_has_no_paper_arm_defaults():
    for cls in (PseudoInverse, OracleInverse, LocalInverse):
        with pytest.raises(TypeError, match="joint_ranges_deg"):
            cls()


def test_the_context_checks_what_it_is_given():
    names = ("a", "b", "c")
    with pytest.raises(ValueError, match="ranges_deg"):
        ArmContext(names, PAPER_RANGES[:2], 2, 3.6, 0.05)
    with pytest.raises(ValueError, match="low < high"):
        ArmContext(names, PAPER_RANGES[:, ::-1], 2, 3.6, 0.05)
    with pytest.raises(ValueError, match="locked_joints"):
        ArmContext(names, PAPER_RANGES, 2, 3.6, 0.05, locked_joints=(3,))
    with pytest.raises(ValueError, match="success_radius"):
        ArmContext(names, PAPER_RANGES, 2, 3.6, 0.0)
    with pytest.raises(ValueError, match="hand_dims"):
        ArmContext(names, PAPER_RANGES, 4, 3.6, 0.05)
    ctx = ArmContext(names, PAPER_RANGES, 2, 3.6, 0.05, locked_joints=(2, 0))
    assert ctx.locked_joints == (0, 2) and ctx.n_joints == 3 and not ctx.ranges_deg.flags.writeable


def test_importing_the_testbed_leaves_controls_methods_as_they_were():
    code = ("import control.methods as m; before = list(m.METHODS); import tasks, tasks.methods, tasks.closed_loop, "
            "tasks.cli.main; print(before == list(m.METHODS) == ['zero', 'transpose', 'pinv', 'oracle', "
            "'inverse-xcsf'], list(tasks.methods.METHODS))")
    p = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, timeout=120,
                       env={"PYTHONPATH": str(ROOT), "MUJOCO_GL": "disable", "PATH": ""})
    assert p.returncode == 0, p.stderr
    assert p.stdout.split(" ", 1)[0] == "True", p.stdout
    assert "'mink', 'plan', 'plan-oracle'" in p.stdout
