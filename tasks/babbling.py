"""Motor babbling: the training samples of an arm's learned models (paper section 4, footnote 3;
SPEC section 3), drawn from a plant (``tasks.plant.Plant``).

A sample is a posture drawn uniformly inside the joint ranges shrunk by the train border, one joint
moved by U(-0.18, 0.18) degrees, and the hand change that movement made (MuJoCo's hand site).

In the continuous plant the arm babbles in time instead (``sample_continuous``): episodes of
``BABBLING_PERIODS`` control periods from a posture drawn as above, at rest, each period's command a
joint-velocity command like the controllers' (a random direction, up to 1.8 degrees per period,
held for ``HOLD_PERIODS`` periods), and a sample per period: the measured posture at its start, the
command, and the hand change over the period (the arm moving, lagging, as it does under control).
"""
from __future__ import annotations

import mujoco
import numpy as np

from tasks.physics import utility_physics
from tasks.plant import Plant
from tasks.postures import normalise_posture, shrink_ranges

__all__ = ["MAX_TRAINING_CHANGE_DEG", "MAX_BABBLING_COMMAND_DEG", "BABBLING_PERIODS", "HOLD_PERIODS",
           "sample_training_data", "sample_continuous"]

#: Training samples move one joint by U(-0.18, 0.18) degrees (paper footnote 3).
MAX_TRAINING_CHANGE_DEG = 0.18
#: The continuous plant's babbling: commands up to the controllers' step (degrees per period, L2),
#: each held for HOLD_PERIODS periods, in episodes of BABBLING_PERIODS periods from rest.
MAX_BABBLING_COMMAND_DEG = 1.8
BABBLING_PERIODS = 25
HOLD_PERIODS = 5


def sample_training_data(n: int, train_border: float, rng: np.random.Generator,
                         max_change_deg: float = MAX_TRAINING_CHANGE_DEG, plant: Plant | None = None):
    """n training samples of SPEC section 3: (context (n, J), joint_change_deg (n, J), hand_change (n, d))
    for an arm of J joints and d hand dimensions (the paper's: 3 and 2).

    - posture uniform inside the ranges shrunk by ``train_border`` (fraction of each range, each side);
      ``context`` is that posture normalised to [0, 1]^J over the full ranges (``normalise_posture``);
    - one joint picked at random moved by U(-max_change_deg, max_change_deg) degrees, the others 0;
      the change returned is the one actually made: clipped at a joint limit (only possible with
      border 0), and with a dynamic plant the posture actually reached minus the start (so there the
      other joints may show tiny coupled movements);
    - ``hand_change`` = hand after - hand before, read from MuJoCo's hand site.

    The plant (by default a kinematic one on a private, cached model) is put back in its state afterwards. The kinematic
    path reuses one MjData and runs only mj_kinematics; same ``rng`` seed, same arrays.
    """
    if not isinstance(rng, np.random.Generator):
        raise TypeError(f"rng must be a numpy Generator (np.random.default_rng(seed)), got {type(rng).__name__}")
    n = int(n)
    if n < 0:
        raise ValueError(f"n must be >= 0, got {n}")
    if not 0.0 < max_change_deg:
        raise ValueError(f"max_change_deg must be positive, got {max_change_deg}")
    plant = plant if plant is not None else Plant("kinematic", physics=utility_physics())
    if plant.mode == "continuous":
        return sample_continuous(n, train_border, rng, plant)
    ranges = plant.ranges_deg
    lo, hi = shrink_ranges(train_border, ranges).T
    n_joints, dims = len(ranges), plant.physics.spec.hand_dims
    start = rng.uniform(lo, hi, size=(n, n_joints))
    joint = rng.integers(0, n_joints, size=n)
    amount = rng.uniform(-max_change_deg, max_change_deg, size=n)
    change = np.zeros((n, n_joints))
    change[np.arange(n), joint] = amount
    change = np.clip(start + change, ranges[:, 0], ranges[:, 1]) - start  # exact zeros stay zeros

    physics = plant.physics
    m, d = physics.model.ptr, physics.data.ptr
    saved = (d.qpos.copy(), d.qvel.copy(), d.ctrl.copy(), d.time)
    hand_before = np.empty((n, dims))
    hand_after = np.empty((n, dims))
    if plant.mode == "kinematic":
        qpos, hand = physics._fast_views()
        for i, (q0, q1) in enumerate(zip(np.radians(start), np.radians(start + change))):
            qpos[:] = q0
            mujoco.mj_kinematics(m, d)
            hand_before[i] = hand
            qpos[:] = q1
            mujoco.mj_kinematics(m, d)
            hand_after[i] = hand
    else:
        for i in range(n):
            _, hand_before[i] = plant.reset(start[i])
            reached, hand_after[i] = plant.step(change[i])
            change[i] = reached - start[i]
    d.qpos[:], d.qvel[:], d.ctrl[:] = saved[0], saved[1], saved[2]
    d.time = saved[3]
    mujoco.mj_forward(m, d)
    return normalise_posture(start, ranges), change, hand_after - hand_before


def sample_continuous(n: int, train_border: float, rng: np.random.Generator, plant: Plant,
                      max_command_deg: float = MAX_BABBLING_COMMAND_DEG):
    """n samples of babbling in the continuous plant (module docstring): (context (n, J), command
    (n, J) degrees per period, hand change over the period (n, d)). Each episode draws its start and
    all its commands at once, so blocks of a multiple of ``BABBLING_PERIODS`` samples draw the same
    stream however a run is cut into blocks; a command that would take a joint out of the ranges
    shrunk by the border is turned back on that joint."""
    if plant.mode != "continuous":
        raise ValueError(f"sample_continuous needs a continuous plant, got {plant.mode!r}")
    n = int(n)
    ranges = plant.ranges_deg
    lo, hi = shrink_ranges(train_border, ranges).T
    n_joints, dims = len(ranges), plant.physics.spec.hand_dims
    contexts, commands, hands = np.empty((n, n_joints)), np.empty((n, n_joints)), np.empty((n, dims))
    segments = -(-BABBLING_PERIODS // HOLD_PERIODS)
    i = 0
    while i < n:
        start = rng.uniform(lo, hi)
        direction = rng.normal(size=(segments, n_joints))
        size = rng.uniform(0.0, max_command_deg, size=segments)
        norm = np.linalg.norm(direction, axis=1)
        command = direction * (size / np.where(norm > 0, norm, 1.0))[:, None]
        posture, hand = plant.reset(start)
        for k in range(min(BABBLING_PERIODS, n - i)):
            u = command[k // HOLD_PERIODS].copy()
            out = (posture + u < lo) | (posture + u > hi)
            u[out] = -u[out]
            after, hand_after = plant.step(u)
            contexts[i], commands[i], hands[i] = posture, u, hand_after - hand
            posture, hand = after, hand_after
            i += 1
    return normalise_posture(np.clip(contexts, ranges[:, 0], ranges[:, 1]), ranges), commands, hands
