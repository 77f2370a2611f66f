"""Inverse control of an arm from a learned (or true) local linear forward model (numpy, with the
inner loops compiled by numba): the controllers (``inverse``), the control from a learned direct
inverse model (``direct_inverse``) and the method registry (``methods``)."""

from .direct_inverse import LocalInverse

from .inverse import (
    DEFAULT_JOINT_RANGES_DEG,
    Controller,
    NoLocalModel,
    OracleInverse,
    PseudoInverse,
    TransposeInverse,
    ZeroJointInverse,
    rescale,
    step_direction,
)
from .methods import INVERSE, LEARNED, METHODS, TRUE, Method, get_method, make_controller

__all__ = [
    "DEFAULT_JOINT_RANGES_DEG",
    "Controller",
    "LocalInverse",
    "NoLocalModel",
    "OracleInverse",
    "PseudoInverse",
    "TransposeInverse",
    "ZeroJointInverse",
    "rescale",
    "step_direction",
    "INVERSE",
    "LEARNED",
    "METHODS",
    "TRUE",
    "Method",
    "get_method",
    "make_controller",
]
