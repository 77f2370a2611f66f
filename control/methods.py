"""The method registry: a control method's name, resolved once, into what it needs and how to
build its controller. The command lines, the reaching suite, the renders and the experiments take
their list of methods from ``METHODS``; adding a method is one entry.

What a method needs (``Method.jacobians``): ``LEARNED`` local models (the match set of a learned
forward model at the current posture), the plant's ``TRUE`` Jacobian (as a one-classifier match
set), or ``INVERSE`` local inverse maps (the match set of a learned direct inverse model: joint
change per hand change, (M, n, d)). The third kind is its own because it is fed other arrays (the
maps go the other way) from another kind of model (a forward model cannot serve it, nor it a
forward method): ``Method.model_kind`` says which model a method needs, so the commands refuse the
wrong one by name. The closed loop (``tasks.closed_loop``) provides each; nothing here knows of XCSF
or MuJoCo. A planner needs more than the match set of each step: the whole model before the first step (to
build its posture graph). ``Method.whole_model`` says so, and the loop then hands the model to the
controller's factory (``model=``) as well as the match sets to the controller.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable

from .direct_inverse import LocalInverse
from .inverse import Controller, OracleInverse, PseudoInverse, TransposeInverse, ZeroJointInverse

__all__ = ["LEARNED", "TRUE", "INVERSE", "Method", "METHODS", "get_method", "make_controller", "register"]

LEARNED = "learned"
TRUE = "true"
INVERSE = "inverse"
#: the model each kind of need is fed from (None: the plant's true Jacobian, no model)
_MODEL_KINDS = {LEARNED: "forward", TRUE: None, INVERSE: "inverse"}


@dataclass(frozen=True)
class Method:
    """One control method: ``name``, what it is fed (``jacobians``: LEARNED, TRUE or INVERSE), the
    ``controller`` factory (keyword arguments go to it), a one-line ``description``;
    ``whole_model``: the factory takes the learned forward model itself (``model=``), a planner's need."""

    name: str
    jacobians: str
    controller: Callable[..., Controller] = field(repr=False)
    description: str = ""
    whole_model: bool = False

    def __post_init__(self):
        if self.jacobians not in _MODEL_KINDS:
            raise ValueError(f"a method's jacobians must be one of {', '.join(_MODEL_KINDS)}, got {self.jacobians!r}")
        if self.whole_model and self.jacobians != LEARNED:
            raise ValueError(f"method {self.name!r}: whole_model needs a learned forward model (jacobians={LEARNED!r})")

    @property
    def needs_model(self) -> bool:
        """True when the method is fed from a learned model (so a model must be given)."""
        return self.model_kind is not None

    @property
    def model_kind(self) -> str | None:
        """'forward' (a learned forward model), 'inverse' (a learned inverse model) or None (no model)."""
        return _MODEL_KINDS[self.jacobians]

    def build(self, **kwargs) -> Controller:
        return self.controller(**kwargs)


METHODS: dict[str, Method] = {m.name: m for m in (
    Method("zero", LEARNED, ZeroJointInverse,
           "the paper's inversion (a): solve for two joints with the third at zero, the zero joint in turn"),
    Method("transpose", LEARNED, TransposeInverse,
           "the paper's inversion (b): iterated transpose descent on the local models"),
    Method("pinv", LEARNED, PseudoInverse,
           "damped pseudo-inverse of the mean local model, null space away from the joint limits"),
    Method("oracle", TRUE, OracleInverse,
           "the pseudo-inverse on the plant's true Jacobian: the closed loop's ceiling"),
    Method("inverse-xcsf", INVERSE, LocalInverse,
           "a learned direct inverse model (XCSF: joint change from hand change), no inversion at run time"),
)}


def register(method: Method) -> Method:
    """Adds a method to ``METHODS`` (a layer above registers what needs more than ``control``, e.g.
    ``tasks`` its ``mink`` on MuJoCo); a second method of the same name is refused."""
    if not isinstance(method, Method):
        raise TypeError(f"register takes a Method, got {type(method).__name__}")
    if method.name in METHODS and METHODS[method.name] is not method:
        raise ValueError(f"a method named {method.name!r} is registered already")
    METHODS[method.name] = method
    return method


def get_method(name: str) -> Method:
    """The registry entry of ``name``, or ValueError listing the valid names."""
    try:
        return METHODS[name]
    except (KeyError, TypeError):
        raise ValueError(f"unknown method {name!r}; valid: {', '.join(METHODS)}") from None


def make_controller(name: str, **kwargs) -> Controller:
    """``get_method(name).build(**kwargs)``."""
    return get_method(name).build(**kwargs)
