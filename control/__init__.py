"""Inverse control of an arm from a learned (or true) local linear forward model (numpy, with the
inner loops compiled by numba): the arm a controller knows (``context``), the controllers
(``inverse``), the control from a learned direct inverse model (``direct_inverse``), the planners
(``planning``, ``planned``) and the methods that need nothing else (``methods``)."""

from .context import ArmContext, Kinematics
from .direct_inverse import LocalInverse
from .inverse import (
    Controller,
    NoLocalModel,
    OracleInverse,
    PseudoInverse,
    TransposeInverse,
    ZeroJointInverse,
    rescale,
    step_direction,
)
from .methods import INVERSE, LEARNED, METHODS, TRUE, Method

__all__ = [
    "ArmContext",
    "Kinematics",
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
]
