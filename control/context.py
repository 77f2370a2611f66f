"""What a controller knows of the arm it controls: one object, the same for every method.

Every method's factory takes it first (``control.methods``: ``factory(context, model, **options)``),
so a controller is built the same way whatever it needs: the joint ranges its null space keeps
away from, the damping the arm's file asks for, the joints the task holds still, and, for the
methods on the plant's own kinematics, those kinematics. Plain arrays and a small protocol: the
testbed (``tasks``) fills it in from an arm's MuJoCo file, and nothing here knows MuJoCo or XCSF.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np

__all__ = ["ArmContext", "Kinematics"]


@runtime_checkable
class Kinematics(Protocol):
    """The plant's true kinematics, for the methods fed the true Jacobian (``oracle``) and their
    planners: the hand at a posture and its Jacobian there, postures in degrees."""

    def hand(self, posture_deg: np.ndarray) -> np.ndarray:
        """The hand position (d,) at a posture (n,) in degrees."""

    def jacobian(self, posture_deg: np.ndarray) -> np.ndarray:
        """d hand / d joint angles (d, n), per RADIAN, at a posture (n,) in degrees."""


@dataclass(frozen=True, eq=False)
class ArmContext:
    """The arm a controller steers (module docstring).

    Parameters
    ----------
    joint_names : tuple of str
        The arm's joints, in the order of postures and commands.
    ranges_deg : (n, 2) array
        Low and high end of each joint's range, degrees: where postures may go.
    hand_dims : int
        2 for a planar arm (goals in its plane), 3 for one that moves in space.
    reach : float
        The hand's largest distance from the first joint (hand units): what lengths scale by.
    success_radius : float
        The distance to the goal within which the task counts a test reached (hand units).
    damping : float or None
        The damped least-squares damping the arm's file asks for (hand units per radian); None:
        each method's own default.
    locked_joints : tuple of int
        Joints the task never moves (indices into ``joint_names``).
    kinematics : Kinematics or None
        The plant's true kinematics, where the testbed provides them (its own type may offer more,
        such as the MuJoCo model a method on the plant's physics builds from).

    Raises
    ------
    ValueError
        A field that is not what it says (shape, a range with low >= high, a locked joint index out
        of range, a non-positive radius or reach).
    """

    joint_names: tuple
    ranges_deg: np.ndarray
    hand_dims: int
    reach: float
    success_radius: float
    damping: float | None = None
    locked_joints: tuple = ()
    kinematics: Kinematics | None = None

    def __post_init__(self):
        names = tuple(self.joint_names)
        ranges = np.array(self.ranges_deg, dtype=float)
        if not names or ranges.shape != (len(names), 2) or not np.all(np.isfinite(ranges)) \
                or np.any(ranges[:, 1] <= ranges[:, 0]):
            raise ValueError(f"ranges_deg must be ({len(names)}, 2) finite [low, high] rows with low < high, one per "
                             f"joint of {names}, got {ranges.tolist()}")
        ranges.setflags(write=False)
        if self.hand_dims not in (2, 3):
            raise ValueError(f"hand_dims must be 2 or 3, got {self.hand_dims!r}")
        for name in ("reach", "success_radius"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float, np.floating)) and math.isfinite(v) and v > 0):
                raise ValueError(f"{name} must be a positive number, got {v!r}")
        if self.damping is not None and not (math.isfinite(self.damping) and self.damping >= 0):
            raise ValueError(f"damping must be None or a number >= 0, got {self.damping!r}")
        locked = tuple(int(j) for j in self.locked_joints)
        if any(not 0 <= j < len(names) for j in locked) or len(set(locked)) != len(locked):
            raise ValueError(f"locked_joints must be distinct indices into {names}, got {self.locked_joints!r}")
        object.__setattr__(self, "joint_names", names)
        object.__setattr__(self, "ranges_deg", ranges)
        object.__setattr__(self, "locked_joints", tuple(sorted(locked)))

    @property
    def n_joints(self) -> int:
        return len(self.joint_names)

    def damping_or(self, default: float) -> float:
        """The file's damping where it sets one, else ``default`` (the method's own).

        Parameters
        ----------
        default : float
            The method's damping.

        Returns
        -------
        float
        """
        return default if self.damping is None else float(self.damping)
