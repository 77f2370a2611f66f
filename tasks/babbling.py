"""Motor babbling: the training samples of an arm's learned models (paper section 4, footnote 3;
SPEC section 3), drawn from a plant (``tasks.physics.Plant``).

A sample is a posture drawn uniformly inside the joint ranges shrunk by the train border, one joint
moved by U(-0.18, 0.18) degrees, and the hand change that movement made (MuJoCo's hand site).
"""
from __future__ import annotations

import mujoco
import numpy as np

from tasks.physics import Plant, utility_physics
from tasks.postures import normalise_posture, shrink_ranges

__all__ = ["MAX_TRAINING_CHANGE_DEG", "sample_training_data"]

#: Training samples move one joint by U(-0.18, 0.18) degrees (paper footnote 3).
MAX_TRAINING_CHANGE_DEG = 0.18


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
