"""Many episodes of the continuous plant side by side: one MuJoCo state (``MjData``) per episode,
the model shared, for the batched engine of ``tasks.closed_loop``.

A continuous arm carries its state from one control period to the next (its speeds, its drive's
reference), so the kinematic plant's trick of placing any posture on one ``MjData``
(``Plant.step_many``) does not apply; each episode gets a copy of the physics instead. Each copy is
reset, set up and stepped by exactly the calls the dm_control task makes on its one physics
(``tasks.reaching.ReachTask``: ``reset_context``, ``set_posture``, ``set_target``, then per period
``begin_period`` and ``step`` of the period's physics steps), so both engines give the same records,
bit for bit.
"""
from __future__ import annotations

from typing import Sequence

import numpy as np

from tasks.physics import ArmPhysics

__all__ = ["ArmFleet"]


class ArmFleet:
    """One physics per episode (``physics.copy``, the model shared), all at the control rate of
    ``physics`` (``ArmPhysics.set_control_rate``)."""

    def __init__(self, physics: ArmPhysics, n: int):
        physics.check_plant("continuous")
        self.arms = []
        for _ in range(int(n)):
            arm = physics.copy(share_model=True, named=False)
            arm.set_control_rate(physics.control_rate_hz)
            self.arms.append(arm)

    def reset(self, starts: Sequence, goals: Sequence) -> tuple[np.ndarray, np.ndarray]:
        """Each arm at rest at its start posture with its goal marker at its goal, as the task's
        episode begins; returns (postures (n, J), hands (n, d))."""
        for arm, start, goal in zip(self.arms, starts, goals):
            with arm.reset_context():
                arm.set_posture(start)
                arm.set_target(goal)
        return self.postures(range(len(self.arms))), self.hands(range(len(self.arms)))

    def step(self, rows: np.ndarray, changes: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """One control period of the arms ``rows`` with their joint-change commands (k, J); returns
        their (postures (k, J), hands (k, d), joint speeds (k, J) in degrees per second)."""
        for i, u in zip(rows, changes):
            arm = self.arms[i]
            arm.begin_period(u)
            arm.step(arm.period_steps)
        return self.postures(rows), self.hands(rows), np.array([self.arms[i].joint_speeds() for i in rows])

    def postures(self, rows) -> np.ndarray:
        return np.array([self.arms[i].posture() for i in rows])

    def hands(self, rows) -> np.ndarray:
        return np.array([self.arms[i].hand_position() for i in rows])

    def effort(self, i: int) -> float | None:
        """Episode ``i``'s effort (``ArmPhysics.effort``), None for an arm its motors do not drive."""
        arm = self.arms[i]
        return arm.effort if arm.drive.counts_effort else None
