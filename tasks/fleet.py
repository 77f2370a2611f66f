"""Many episodes of the continuous plant side by side, for the batched engine of
``tasks.closed_loop``: one MuJoCo model and one ``MjData``, each episode's state kept apart.

A continuous arm carries its state from one control period to the next (its speeds, its drive's
reference), so the kinematic plant's trick of placing any posture on one ``MjData``
(``Plant.step_many``) does not apply. Nor does an ``MjData`` per episode: each holds MuJoCo's
arena, 13 MB by default, so 2048 episodes side by side would need 28 GB. Instead each episode
keeps MuJoCo's integration state (``mjSTATE_INTEGRATION``: everything the next step depends on,
the solver's warm start included; a few hundred bytes) and its own drive (``tasks.drive``: the
reference and its ramp), swapped in for its period and out after it. Each episode is reset, set up
and stepped by exactly the calls the dm_control task makes on its physics (``reset_context``,
``set_posture``, ``set_target``, then per period ``begin_period`` and ``step``), so both engines give
the same records, bit for bit (``tests/tasks/test_continuous.py``).
"""
from __future__ import annotations

from typing import Sequence

import mujoco
import numpy as np

from tasks.drive import Drive
from tasks.physics import ArmPhysics

__all__ = ["ArmFleet"]

_STATE = mujoco.mjtState.mjSTATE_INTEGRATION


class ArmFleet:
    """``n`` episodes of the arm of ``physics`` at its control rate (``ArmPhysics.set_control_rate``),
    on a private copy of it."""

    def __init__(self, physics: ArmPhysics, n: int):
        physics.check_plant("continuous")
        self.physics = physics.copy(share_model=True, named=False)
        self.physics.set_control_rate(physics.control_rate_hz)
        m = self.physics.model.ptr
        p = self.physics
        self.drives = [Drive.of(m, p.spec, p._qadr, p._dofadr) for _ in range(int(n))]
        self.states = np.zeros((int(n), mujoco.mj_stateSize(m, _STATE)))
        self.efforts = np.zeros(int(n))

    def _enter(self, i: int) -> None:
        p = self.physics
        p.drive, p.effort = self.drives[i], self.efforts[i]
        mujoco.mj_setState(p.model.ptr, p.data.ptr, self.states[i], _STATE)

    def _leave(self, i: int) -> None:
        p = self.physics
        mujoco.mj_getState(p.model.ptr, p.data.ptr, self.states[i], _STATE)
        self.efforts[i] = p.effort

    def reset(self, starts: Sequence, goals: Sequence) -> tuple[np.ndarray, np.ndarray]:
        """Each episode at rest at its start posture with its goal marker at its goal, as the task's
        episode begins; returns (postures (n, J), hands (n, d))."""
        p = self.physics
        postures, hands = [], []
        for i, (start, goal) in enumerate(zip(starts, goals)):
            p.drive = self.drives[i]
            with p.reset_context():
                p.set_posture(start)
                p.set_target(goal)
            self.efforts[i] = p.effort
            self._leave(i)
            postures.append(p.posture())
            hands.append(p.hand_position())
        return np.array(postures), np.array(hands)

    def step(self, rows: np.ndarray, changes: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """One control period of the episodes ``rows`` with their joint-change commands (k, J);
        returns their (postures (k, J), hands (k, d), joint speeds (k, J) in degrees per second)."""
        p = self.physics
        k = len(rows)
        n, d = p.spec.n_joints, p.spec.hand_dims
        postures, hands, speeds = np.empty((k, n)), np.empty((k, d)), np.empty((k, n))
        for j, (i, u) in enumerate(zip(rows, changes)):
            self._enter(i)
            p.begin_period(u)
            p.step(p.period_steps)
            self._leave(i)
            postures[j], hands[j], speeds[j] = p.posture(), p.hand_position(), p.joint_speeds()
        return postures, hands, speeds

    def effort(self, i: int) -> float | None:
        """Episode ``i``'s effort (``ArmPhysics.effort``), None for an arm its motors do not drive."""
        return float(self.efforts[i]) if self.drives[i].counts_effort else None
