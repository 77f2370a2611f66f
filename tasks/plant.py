"""The plant: what the learner and the controllers act on, joint changes (degrees) in, posture and
hand out, one control step of an arm's physics (``tasks.physics.ArmPhysics.move``) in any plant
mode (``tasks.plant_modes``)."""

from __future__ import annotations

import numpy as np

from tasks.physics import ArmPhysics, load_physics
from tasks.plant_modes import DEFAULT_CONTROL_RATE_HZ, PLANT_MODES
from tasks.postures import finite_vector

__all__ = ["Plant"]


class Plant:
    """What the learner and the controllers act on: joint changes (degrees) in, posture and hand out.

    A control step is ``ArmPhysics.move`` in ``mode`` ('kinematic', 'dynamic' or 'continuous', at
    ``control_rate`` Hz), so the plant and the reaching task (``tasks.reaching.ReachTask``) mean the
    same thing by it. Hand positions are the arm's hand point's. The plant starts wherever
    ``physics`` is (a fresh model: all joints at 0).
    """

    def __init__(self, mode: str = "kinematic", physics: ArmPhysics | None = None,
                 control_rate: float = DEFAULT_CONTROL_RATE_HZ):
        if mode not in PLANT_MODES:
            raise ValueError(f"plant mode must be one of {PLANT_MODES}, got {mode!r}")
        self.mode = mode
        self.physics = physics if physics is not None else load_physics()
        if mode != "kinematic":
            self.physics.check_plant(mode)
        if mode == "continuous":
            self.physics.set_control_rate(control_rate)
        self.last_settle_steps = 0  # physics steps the last dynamic step took
        self.ranges_deg = self.physics.joint_ranges_deg()

    def posture(self) -> np.ndarray:
        return self.physics.posture()

    def hand_position(self) -> np.ndarray:
        return self.physics.hand_position()

    def reset(self, posture_deg):
        """Puts the arm at rest at ``posture_deg``; returns (posture_deg, hand_xy)."""
        self.physics.set_posture(posture_deg)
        return self.posture(), self.hand_position()

    def step(self, joint_change_deg):
        """Moves by ``joint_change_deg`` (n,), clipped to the ranges; returns (posture_deg, hand) reached."""
        change = finite_vector(joint_change_deg, len(self.ranges_deg), "joint_change_deg")
        self.last_settle_steps = self.physics.move(change, self.mode)
        return self.posture(), self.hand_position()

    def step_many(self, postures_deg, joint_changes_deg, angles: bool = False):
        """Kinematic mode only: ``ArmPhysics.place_many`` (each row what ``step`` gives from that
        posture; with ``angles`` also the joint angles in radians) after checking the shapes and
        values."""
        if self.mode != "kinematic":
            raise ValueError("step_many needs a kinematic plant (a dynamic arm has a state beyond its posture)")
        P = np.asarray(postures_deg, dtype=float)
        U = np.asarray(joint_changes_deg, dtype=float)
        n = len(self.ranges_deg)
        if P.ndim != 2 or P.shape[1] != n or U.shape != P.shape:
            raise ValueError(f"postures_deg and joint_changes_deg must both have shape (k, {n}), got {P.shape} and "
                             f"{U.shape}")
        if not (np.isfinite(P).all() and np.isfinite(U).all()):
            raise ValueError("postures_deg and joint_changes_deg must be finite")
        return self.physics.place_many(P, U, angles)


