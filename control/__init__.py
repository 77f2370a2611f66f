"""Inverse control of the arm from a learned (or true) local linear forward model (numpy, with the
inner loops compiled by numba)."""

from .inverse import (
    CONTROLLERS,
    DEFAULT_JOINT_RANGES_DEG,
    Controller,
    NoLocalModel,
    OracleInverse,
    PseudoInverse,
    TransposeInverse,
    ZeroJointInverse,
    make_controller,
    rescale,
    step_direction,
)

__all__ = [
    "CONTROLLERS",
    "DEFAULT_JOINT_RANGES_DEG",
    "Controller",
    "NoLocalModel",
    "OracleInverse",
    "PseudoInverse",
    "TransposeInverse",
    "ZeroJointInverse",
    "make_controller",
    "rescale",
    "step_direction",
]
