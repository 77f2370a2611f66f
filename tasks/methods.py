"""The testbed's control methods, listed in one place: ``control``'s own five (``control.methods``),
and the three that need more than plain arrays: ``mink`` (mink's differential IK on the plant's
MuJoCo model, a second ceiling beside ``oracle``), ``plan`` (a posture-space planner over the
learned model's classifiers) and ``plan-oracle`` (the same planner on the plant's true kinematics,
``plan``'s ceiling). Every factory has ``control.methods``' one signature,
``factory(context, model, **options)``; the modules behind the three are imported when a controller
is first built (mink takes a second to import), so the command lines can list the methods at once.

Importing this module changes no other module's list: ``control.methods.METHODS`` stays control's.
"""
from __future__ import annotations

from types import MappingProxyType
from typing import Mapping

from control.context import ArmContext
from control.inverse import Controller
from control.methods import LEARNED, TRUE, Method
from control.methods import METHODS as CONTROL_METHODS

__all__ = ["METHODS", "get_method", "needs_model_message"]

_MINK_OPTIONS = ("step_deg", "norm", "approach", "lookahead", "damping", "posture_cost", "posture_gain", "min_progress",
                 "limit_gain", "dt", "solver")
#: tasks.planning's PLANNED_OPTIONS + PLANNER_OPTIONS, written out: importing tasks.planning here would
#: import MuJoCo before a command line is parsed (tests/test_methods.py checks the two agree)
_PLAN_OPTIONS = ("step_deg", "norm", "approach", "always_plan", "drift_tolerance", "waypoint_tolerance_deg",
                 "patience", "max_plans", "damping", "hand_weight", "goal_tolerance", "link", "max_correction_deg",
                 "patience_simulated")


def mink_inverse(context: ArmContext, model=None, **options) -> Controller:
    """``tasks.anchors.MinkInverse`` on the MuJoCo model of the arm's true kinematics; where the arm's
    file sets the controllers' damping (hand units per radian, as the oracle's), mink's
    Levenberg-Marquardt term is its square (mink adds it to J^T J, the oracle its square to J J^T)."""
    from tasks.anchors import MinkInverse
    from tasks.physics import TrueKinematics

    if not isinstance(context.kinematics, TrueKinematics):
        raise ValueError("method 'mink' solves its IK on the plant's MuJoCo model: the arm context must carry the "
                         f"plant's kinematics (tasks.physics.TrueKinematics), got {type(context.kinematics).__name__}")
    if context.damping is not None:
        options.setdefault("damping", context.damping ** 2)
    return MinkInverse(context.kinematics.physics, **options)


def plan(context: ArmContext, model=None, **options) -> Controller:
    """``tasks.planning.plan_controller``: the planner over the learned forward model ``model``."""
    from tasks.planning import plan_controller

    return plan_controller(context, model, **options)


def plan_oracle(context: ArmContext, model=None, **options) -> Controller:
    """``tasks.planning.plan_oracle_controller``: the planner on the arm's true kinematics."""
    from tasks.planning import plan_oracle_controller

    return plan_oracle_controller(context, **options)


#: Every method of the testbed, by name: control's five, then mink, plan, plan-oracle.
METHODS: Mapping[str, Method] = MappingProxyType({**CONTROL_METHODS, **{m.name: m for m in (
    Method("mink", TRUE, mink_inverse,
           "mink's differential IK on the true model (MuJoCo): a second ceiling beside oracle", _MINK_OPTIONS),
    Method("plan", LEARNED, plan,
           "plans a path in posture space over the learned model's classifiers (greedy where the model says "
           "greedy reaches), follows it, re-plans on drift", _PLAN_OPTIONS),
    Method("plan-oracle", TRUE, plan_oracle,
           "the posture-space planner on the true kinematics (MuJoCo): plan's ceiling", _PLAN_OPTIONS),
)}})


def get_method(name: str) -> Method:
    """The method called ``name``, or ValueError listing the valid names.

    Parameters
    ----------
    name : str
        A name of ``METHODS``.

    Returns
    -------
    Method

    Raises
    ------
    ValueError
        An unknown name (the message lists the valid ones).
    """
    try:
        return METHODS[name]
    except (KeyError, TypeError):
        raise ValueError(f"unknown method {name!r}; valid: {', '.join(METHODS)}") from None


def needs_model_message(method: Method) -> str:
    """Why ``method`` cannot run without a model, and how to get one (one wording for every command).

    Parameters
    ----------
    method : Method
        A method on a learned model.

    Returns
    -------
    str
        The message.
    """
    train = "xcsf-arm train --inverse" if method.model_kind == "inverse" else "xcsf-arm train"
    article = "an" if method.model_kind == "inverse" else "a"
    free = ", ".join(n for n, m in METHODS.items() if not m.needs_model)
    return (f"method {method.name!r} needs {article} {method.model_kind} model: train one with '{train}' and give "
            f"it with --model MODEL (the methods on the true Jacobian run without one: {free})")
