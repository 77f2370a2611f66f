"""What a method is fed each step (``control.methods.Method.needs``), as one interface: the local
maps at a posture, given the hand and the goal, for one episode (``at``) or for many side by side
(``batch``, the batched engine's).

- ``ForwardFeed``: a learned forward model's match set (``ArmForwardModel.jacobians``);
- ``InverseFeed``: a learned inverse model's maps (``ArmInverseModel.inverse_maps``), toward the goal
  (a model whose conditions see the wanted direction uses it);
- ``TrueFeed``: the plant's true Jacobian as a one-classifier match set: at the episode's own
  physics for one episode; for many, at the joint angles the batched engine's plant holds
  (``at_angles``) or from the plant's kinematics (``batch``).

``feed_for(method, model, physics)`` picks the feed and refuses a missing model or one of the other
kind by name. A model of the testbed's own kinds is fed by its type; anything else must be a
``Feed`` already (a test's stand-in model, say).
"""
from __future__ import annotations

from typing import Any, Protocol, runtime_checkable

import numpy as np

from control.context import Kinematics
from control.methods import Method
from tasks.learned.base import ArmModel
from tasks.learned.forward import ArmForwardModel
from tasks.learned.inverse import ArmInverseModel
from tasks.learned.record import wrong_kind_message
from tasks.methods import needs_model_message
from tasks.physics import ArmPhysics
from tasks.postures import measured_postures

__all__ = ["Feed", "ForwardFeed", "InverseFeed", "TrueFeed", "feed_for"]

Maps = tuple  # (maps (M, ...), numerosity (M,), fitness (M,))


@runtime_checkable
class Feed(Protocol):
    """The local maps a controller is fed (module docstring)."""

    def at(self, posture_deg: np.ndarray, hand: np.ndarray, goal: np.ndarray) -> Maps:
        """(maps (M, d, n) or (M, n, d), numerosity (M,), fitness (M,)) at one posture."""

    def batch(self, postures_deg: np.ndarray, hands: np.ndarray, goals: np.ndarray) -> tuple:
        """The maps at each of k postures in one call: (maps (S, ...), numerosity (S,), fitness (S,),
        offsets (k + 1,)), posture r's being rows ``offsets[r]:offsets[r + 1]``."""


def _stacked(parts: list[Maps]) -> tuple:
    """One batch of per-posture maps (``Feed.batch``'s layout)."""
    offsets = np.zeros(len(parts) + 1, np.int64)
    offsets[1:] = np.cumsum([len(p[0]) for p in parts])
    if not parts:
        return np.zeros((0, 0, 0)), np.zeros(0), np.zeros(0), offsets
    return (np.concatenate([p[0] for p in parts]), np.concatenate([p[1] for p in parts]),
            np.concatenate([p[2] for p in parts]), offsets)


def _measured(model: ArmModel, postures_deg) -> np.ndarray:
    """The plant's measured postures on the model's ranges (a simulated arm may stand a hair beyond a
    limit, ``tasks.postures.PLANT_SLACK_DEG``)."""
    return measured_postures(postures_deg, np.asarray(model.arm_record["ranges_deg"], dtype=float), model.joint_names)


class ForwardFeed:
    """A learned forward model's match set: Jacobians per radian (``ArmForwardModel``)."""

    def __init__(self, model: ArmForwardModel):
        self.model = model

    def at(self, posture_deg, hand, goal) -> Maps:
        return self.model.jacobians(_measured(self.model, posture_deg))

    def batch(self, postures_deg, hands, goals) -> tuple:
        return self.model.jacobians_batch(_measured(self.model, postures_deg))


class InverseFeed:
    """A learned inverse model's maps toward the goal: joint change per hand change (``ArmInverseModel``)."""

    def __init__(self, model: ArmInverseModel):
        self.model = model

    def at(self, posture_deg, hand, goal) -> Maps:
        return self.model.inverse_maps(_measured(self.model, posture_deg),
                                       np.asarray(goal, dtype=float) - np.asarray(hand, dtype=float))

    def batch(self, postures_deg, hands, goals) -> tuple:
        directions = np.asarray(goals, dtype=float) - np.asarray(hands, dtype=float)
        return self.model.inverse_maps_batch(postures_deg, directions if self.model.context != "posture" else None)


class TrueFeed:
    """The plant's true Jacobian as a one-classifier match set: one episode's from its own physics
    at its current posture (``at``), many episodes' from the plant's kinematics (``batch``)."""

    _one = np.ones(1)

    def __init__(self, physics: ArmPhysics, kinematics: Kinematics | None = None):
        self.physics = physics
        self.kinematics = kinematics

    def at(self, posture_deg, hand, goal) -> Maps:
        return self.physics.hand_jacobian()[None], self._one, self._one

    def batch(self, postures_deg, hands, goals) -> tuple:
        if self.kinematics is None:
            raise ValueError("the true Jacobian of many postures needs the plant's kinematics")
        return _stacked([(self.kinematics.jacobian(p)[None], self._one, self._one) for p in postures_deg])

    def at_angles(self, angles_rad) -> tuple:
        """``batch``'s layout for k episodes of this feed's physics (the batched engine's plant), at
        the joint angles (k, n) in radians as MuJoCo holds them: each episode's Jacobian what ``at``
        gives on the episode's own physics, to the bit (``ArmPhysics.hand_jacobians``)."""
        J = self.physics.hand_jacobians(angles_rad)
        return J, np.ones(len(J)), np.ones(len(J)), np.arange(len(J) + 1, dtype=np.int64)


def feed_for(method: Method, model: Any, physics: ArmPhysics, kinematics: Kinematics | None = None) -> Feed:
    """What ``method`` is fed (module docstring).

    Raises
    ------
    ValueError
        A method on a learned model without one, or with a model of the other kind.
    TypeError
        A model that is neither of the testbed's kinds nor a ``Feed``.
    """
    if not method.needs_model:
        return TrueFeed(physics, kinematics)
    if model is None:
        raise ValueError(needs_model_message(method))
    wanted = ArmForwardModel if method.model_kind == "forward" else ArmInverseModel
    if isinstance(model, wanted):
        return ForwardFeed(model) if wanted is ArmForwardModel else InverseFeed(model)
    if isinstance(model, ArmModel):
        why = wrong_kind_message("the model", model.MODEL_KIND, method.model_kind)
        raise ValueError(f"method {method.name!r}: {why}")
    if isinstance(model, Feed):
        return model
    raise TypeError(f"method {method.name!r} is fed by a learned {method.model_kind} model ({wanted.__name__}) or a "
                    f"Feed, got {type(model).__name__}")
