"""The arm-control testbed: arms (MJCF files, their physics and plant), the reaching task, the closed
loop, experiments, renders, plots and commands.

Importing it registers the control methods that need more than ``control`` beside its own:
``mink`` (``tasks.anchors``: mink's differential IK on the true model, a second ceiling beside
``oracle``), imported when first built (mink takes a second to import); ``plan`` and
``plan-oracle`` (``tasks.planning``: a posture-space planner over the learned model, and over the
true kinematics as its ceiling).
"""
from control.methods import LEARNED, TRUE, Method, register


def _mink_controller(arm_path=None, **kwargs):
    """``tasks.anchors.mink_controller`` for the arm at ``arm_path`` (default the paper's)."""
    from tasks.anchors import mink_controller

    return mink_controller(**kwargs) if arm_path is None else mink_controller(arm_path, **kwargs)


register(Method("mink", TRUE, _mink_controller,
                "mink's differential IK on the true model (MuJoCo): a second ceiling beside oracle"))


def _plan_controller(model=None, arm_path=None, joint_ranges_deg=None, damping=0.05, locked_joints=(), **kwargs):
    """``tasks.planning.plan_controller`` (imported when first built)."""
    from tasks.planning import plan_controller

    return plan_controller(model, arm_path, joint_ranges_deg, damping, locked_joints=locked_joints, **kwargs)


def _plan_oracle_controller(arm_path=None, joint_ranges_deg=None, damping=0.01, locked_joints=(), **kwargs):
    """``tasks.planning.plan_oracle_controller`` (imported when first built)."""
    from tasks.planning import plan_oracle_controller

    return plan_oracle_controller(arm_path, joint_ranges_deg, damping, locked_joints=locked_joints, **kwargs)


register(Method("plan", LEARNED, _plan_controller,
                "plans a path in posture space over the learned model's classifiers (greedy where the model "
                "says greedy reaches), follows it, re-plans on drift", whole_model=True))
register(Method("plan-oracle", TRUE, _plan_oracle_controller,
                "the posture-space planner on the true kinematics (MuJoCo): plan's ceiling"))
