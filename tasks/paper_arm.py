"""The three-joint planar arm of the paper (section 4, footnote 3; SPEC section 3): its constants,
its MJCF file ``models/planar_arm.xml`` and its analytic kinematics (the formula of SPEC section 3),
which check MuJoCo's model and draw the arm; the testbed itself reads every arm, this one
included, from its file (``tasks.arm_spec``, ``tasks.physics``).

Units: postures in DEGREES (the paper's unit), Jacobians per RADIAN (what ``control.inverse``
expects), lengths in the paper's arm units.
"""
from __future__ import annotations

import numpy as np

from tasks.arms import model_path

__all__ = ["LIMB_LENGTHS", "REACH", "JOINT_NAMES", "JOINT_RANGES_DEG", "MODEL_PATH", "forward_kinematics",
           "analytic_jacobian", "joint_positions", "is_paper_arm"]


def _frozen(a) -> np.ndarray:
    a = np.array(a, dtype=float)
    a.setflags(write=False)
    return a


#: Upper arm, forearm, hand limb (arm units).
LIMB_LENGTHS = _frozen([1.4, 1.4, 0.8])
#: Distance from the base to the hand with the arm stretched.
REACH = float(LIMB_LENGTHS.sum())
JOINT_NAMES = ("shoulder", "elbow", "wrist")
#: (3, 2): low and high end of each joint's range in degrees, in JOINT_NAMES order.
JOINT_RANGES_DEG = _frozen([[-60.0, 150.0], [0.0, 150.0], [-10.0, 150.0]])
#: The paper's arm's MJCF file.
MODEL_PATH = model_path("planar_arm.xml")


def forward_kinematics(posture_deg) -> np.ndarray:
    """Hand position(s): (..., 3) postures in degrees -> (..., 2) xy. The formula of SPEC section 3."""
    phi = np.cumsum(np.radians(np.asarray(posture_deg, dtype=float)), axis=-1)
    return np.stack([np.cos(phi) @ LIMB_LENGTHS, np.sin(phi) @ LIMB_LENGTHS], axis=-1)


def analytic_jacobian(posture_deg) -> np.ndarray:
    """d hand / d joint angle, per RADIAN: (..., 3) postures in degrees -> (..., 2, 3).

    Joint j turns every limb from j outwards, so column j sums those limbs' contributions.
    """
    phi = np.cumsum(np.radians(np.asarray(posture_deg, dtype=float)), axis=-1)
    dx = -LIMB_LENGTHS * np.sin(phi)  # each limb's x-velocity per radian of its absolute angle
    dy = LIMB_LENGTHS * np.cos(phi)
    # suffix sums: column j = sum over limbs k >= j
    jx = np.flip(np.cumsum(np.flip(dx, -1), -1), -1)
    jy = np.flip(np.cumsum(np.flip(dy, -1), -1), -1)
    return np.stack([jx, jy], axis=-2)


def joint_positions(posture_deg) -> np.ndarray:
    """(..., 3) postures in degrees -> (..., 4, 2): base, elbow, wrist, hand (the same numbers as
    MuJoCo's bodies, tested), for drawing the arm."""
    phi = np.cumsum(np.radians(np.asarray(posture_deg, dtype=float)), axis=-1)
    seg = np.stack([np.cos(phi), np.sin(phi)], axis=-1) * LIMB_LENGTHS[:, None]
    pts = np.cumsum(seg, axis=-2)
    zero = np.zeros(pts.shape[:-2] + (1, 2))
    return np.concatenate([zero, pts], axis=-2)


def is_paper_arm(spec) -> bool:
    """Whether an arm (its ``ArmSpec``) is the paper's: ``MODEL_PATH`` read with its defaults (its
    joints, its ``hand`` site, its ranges)."""
    return (spec.path.resolve() == MODEL_PATH.resolve() and tuple(spec.joint_names) == JOINT_NAMES
            and (spec.hand.kind, spec.hand.name) == ("site", "hand") and not spec.joint_ranges)
