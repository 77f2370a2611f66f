"""An arm's learned models, in one home: what every model shares (``base``), the forward model
(``forward``: hand change from joint change, the paper's), the direct inverse model (``inverse``),
the model file's arm record and its messages (``record``) and the loader of either kind
(``loader``). How they are trained: ``tasks.training``."""

from tasks.learned.base import JOINT_SCALE_DEG, ArmModel
from tasks.learned.forward import ArmForwardModel, PostureConditions
from tasks.learned.inverse import ArmInverseModel
from tasks.learned.loader import load_model
from tasks.learned.record import ModelLoadError

__all__ = ["JOINT_SCALE_DEG", "ArmModel", "ArmForwardModel", "ArmInverseModel", "PostureConditions", "ModelLoadError",
           "load_model"]
