"""The control tests' arms: the paper's joint ranges, the ``ArmContext`` of an arm, and the
controllers of ``control.methods``' names built directly from their classes (each test states the
ranges and locked joints it means; the factories themselves are tested in ``test_methods.py``)."""
import numpy as np

from control import LocalInverse, OracleInverse, PseudoInverse, TransposeInverse, ZeroJointInverse
from control.context import ArmContext

#: Shoulder, elbow, wrist ranges in degrees (paper footnote 3, SPEC section 3).
PAPER_RANGES = np.array([[-60.0, 150.0], [0.0, 150.0], [-10.0, 150.0]])

CLASSES = {"zero": ZeroJointInverse, "transpose": TransposeInverse, "pinv": PseudoInverse, "oracle": OracleInverse,
           "inverse-xcsf": LocalInverse}


def context(joint_ranges_deg=PAPER_RANGES, locked_joints=(), hand_dims=2, damping=None) -> ArmContext:
    """The ArmContext of an arm with these joint ranges (default the paper's: 3 joints, planar)."""
    ranges = np.asarray(joint_ranges_deg, dtype=float)
    names = tuple(f"joint{j}" for j in range(len(ranges)))
    return ArmContext(names, ranges, hand_dims, 3.6, 0.05, damping, tuple(locked_joints))


def make_controller(name, **kwargs):
    """The controller class of method ``name`` with ``kwargs`` (the paper's ranges where it takes
    ranges and none are given); ValueError naming the valid methods for an unknown name."""
    if name not in CLASSES:
        raise ValueError(f"unknown method {name!r}; valid: {', '.join(CLASSES)}")
    cls = CLASSES[name]
    if cls in (PseudoInverse, OracleInverse, LocalInverse):
        kwargs.setdefault("joint_ranges_deg", PAPER_RANGES)
    return cls(**kwargs)
