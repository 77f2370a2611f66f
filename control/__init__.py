"""Inverse control of an arm from a learned (or true) local linear forward model (numpy, with the
inner loops compiled by numba): the controllers (``inverse``) and the method registry (``methods``)."""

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
from .methods import LEARNED, METHODS, TRUE, Method, get_method, make_controller

__all__ = [
    "DEFAULT_JOINT_RANGES_DEG",
    "Controller",
    "NoLocalModel",
    "OracleInverse",
    "PseudoInverse",
    "TransposeInverse",
    "ZeroJointInverse",
    "rescale",
    "step_direction",
    "LEARNED",
    "METHODS",
    "TRUE",
    "Method",
    "get_method",
    "make_controller",
]
