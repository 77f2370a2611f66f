"""The control methods that need nothing beyond ``control``: a name each, what the method is fed,
and how its controller is built.

Every method's factory has one signature, ``factory(context, model, **options)``: the arm
(``control.context.ArmContext``: joint ranges, damping, locked joints, true kinematics), the learned
model where the method needs one (None otherwise; a planner reads the whole model, the others are
fed its match sets step by step) and the method's own options, whose names ``Method.options``
lists. So the testbed builds every controller the same way, without looking into a signature.

What a method is fed (``Method.needs``): ``LEARNED`` local models (the match set of a learned
forward model at the current posture), the plant's ``TRUE`` Jacobian (as a one-classifier match
set), or ``INVERSE`` local inverse maps (the match set of a learned direct inverse model: joint
change per hand change, (M, n, d)). ``Method.model_kind`` says which learned model that is, so a
model of the other kind is refused by name. The testbed's full list, with the methods that need
MuJoCo or a learned model's structure (mink, the planners), is assembled in ``tasks.methods``;
importing it changes nothing here.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any, Callable, Mapping

from .context import ArmContext
from .direct_inverse import LocalInverse
from .inverse import Controller, OracleInverse, PseudoInverse, TransposeInverse, ZeroJointInverse

__all__ = ["LEARNED", "TRUE", "INVERSE", "MODEL_KINDS", "Method", "METHODS"]

LEARNED = "learned"
TRUE = "true"
INVERSE = "inverse"
#: the learned model each need is fed from (None: the plant's true Jacobian, no model)
MODEL_KINDS = {LEARNED: "forward", TRUE: None, INVERSE: "inverse"}

#: A method's factory: ``factory(context, model, **options) -> Controller``.
Factory = Callable[..., Controller]


@dataclass(frozen=True)
class Method:
    """One control method.

    Parameters
    ----------
    name : str
        The name commands and records use.
    needs : str
        What it is fed: ``LEARNED``, ``TRUE`` or ``INVERSE`` (module docstring).
    factory : callable
        ``factory(context, model, **options)`` builds its controller.
    description : str
        One line for ``--help`` and tables.
    options : tuple of str
        The option names ``factory`` takes beyond the context and the model.
    """

    name: str
    needs: str
    factory: Factory = field(repr=False)
    description: str = ""
    options: tuple = ()

    def __post_init__(self):
        if self.needs not in MODEL_KINDS:
            raise ValueError(f"a method's needs must be one of {', '.join(MODEL_KINDS)}, got {self.needs!r}")

    @property
    def needs_model(self) -> bool:
        """True when the method is fed from a learned model (so a model must be given)."""
        return self.model_kind is not None

    @property
    def model_kind(self) -> str | None:
        """'forward' (a learned forward model), 'inverse' (a learned inverse model) or None (no model)."""
        return MODEL_KINDS[self.needs]

    def build(self, context: ArmContext, model: Any = None, **options) -> Controller:
        """The method's controller for the arm of ``context``.

        Raises
        ------
        TypeError
            ``context`` is not an ``ArmContext``.
        ValueError
            An option the method does not take (the message lists those it does), or a bad value.
        """
        if not isinstance(context, ArmContext):
            raise TypeError(f"method {self.name!r} is built for an ArmContext, got {type(context).__name__}")
        unknown = sorted(set(options) - set(self.options))
        if unknown:
            raise ValueError(f"method {self.name!r} takes no option {', '.join(map(repr, unknown))}; its options: "
                             f"{', '.join(self.options) or 'none'}")
        return self.factory(context, model, **options)


# --------------------------------------------------------------------------------------------------
# the factories: what each controller takes of the arm


def _damped(context: ArmContext, options: dict) -> dict:
    """``options`` with the arm file's damping where it sets one and the options do not."""
    if context.damping is not None:
        options.setdefault("damping", context.damping)
    return options


def zero_joint(context: ArmContext, model=None, **options) -> ZeroJointInverse:
    return ZeroJointInverse(locked_joints=context.locked_joints, **options)


def transpose(context: ArmContext, model=None, **options) -> TransposeInverse:
    return TransposeInverse(locked_joints=context.locked_joints, **options)


def pseudo_inverse(context: ArmContext, model=None, **options) -> PseudoInverse:
    return PseudoInverse(joint_ranges_deg=context.ranges_deg, locked_joints=context.locked_joints,
                         **_damped(context, options))


def oracle(context: ArmContext, model=None, **options) -> OracleInverse:
    return OracleInverse(joint_ranges_deg=context.ranges_deg, locked_joints=context.locked_joints,
                         **_damped(context, options))


def local_inverse(context: ArmContext, model=None, **options) -> LocalInverse:
    return LocalInverse(joint_ranges_deg=context.ranges_deg, locked_joints=context.locked_joints, **options)


_STEP = ("step_deg", "norm", "approach")
_NULL_SPACE = ("null_gain", "secondary", "posture_goal_deg")

METHODS: Mapping[str, Method] = MappingProxyType({m.name: m for m in (
    Method("zero", LEARNED, zero_joint,
           "the paper's inversion (a): solve for two joints with the third at zero, the zero joint in turn",
           _STEP + ("singular_tol",)),
    Method("transpose", LEARNED, transpose,
           "the paper's inversion (b): iterated transpose descent on the local models",
           _STEP + ("iterations", "rate", "units")),
    Method("pinv", LEARNED, pseudo_inverse,
           "damped pseudo-inverse of the mean local model, null space away from the joint limits",
           _STEP + ("damping",) + _NULL_SPACE),
    Method("oracle", TRUE, oracle,
           "the pseudo-inverse on the plant's true Jacobian: the closed loop's ceiling",
           _STEP + ("damping",) + _NULL_SPACE),
    Method("inverse-xcsf", INVERSE, local_inverse,
           "a learned direct inverse model (XCSF: joint change from hand change), no inversion at run time",
           _STEP + _NULL_SPACE),
)})

