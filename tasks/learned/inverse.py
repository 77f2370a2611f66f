"""An arm's direct inverse model learned by XCSF: the joint change that gives a wanted hand change
(the paper's outlook, section 6: "optimize the inverse representation directly instead of the
forward predictive representation"). How it is trained: ``tasks.training`` (``inverse=True``), from
the very motor babbling of the forward model.

For an arm of n joints and d hand dimensions XCSF sees, per babbling sample,

- condition input (context): the posture normalised to [0, 1]^n, as the forward model's;
- prediction input: the hand change divided by ``hand_scale`` (``radians(0.18) * reach``: the most
  one babbling step can move the hand), so it lies in [-1, 1] as the forward model's joint input
  does (the RLS prior ``rls_delta * I`` assumes inputs of order 1, ``tasks.learned.forward``);
- target: the joint change divided by ``joint_scale_deg`` = 0.18 degrees (n outputs).

So each classifier holds a local linear inverse ``dq = B dx`` over its posture region. Why it is
worth learning, and what it converges to on a redundant arm: babbling moves one joint at a time by
U(-0.18, 0.18) degrees, so the joint changes have zero mean and an isotropic covariance
``s I``. Least squares of dq on dx = J dq gives ``B = s J^T (s J J^T)^-1 = J^+``, the pseudo-inverse:
of the one-to-many inverse (every dq + null-space movement gives the same dx) the averaging keeps the
minimum-norm member, because the null-space parts of the babbled dq average out. What is left over,
the null-space part of each sample, is noise XCSF cannot explain (``noise_floor``): the error
threshold ``eps0`` must lie above it (``INVERSE_EPS0``), or no classifier is ever accurate.

``inverse_maps(posture_deg)`` gives the match set's maps in RADIANS of joint change per hand unit
(what ``control.direct_inverse.LocalInverse`` takes): ``B = W[:, :, 1:] * radians(0.18) / hand_scale``;
the offset column (ideally 0: no hand change, no joint change) is left out, as the forward model's.

The file: the XCSF's ``.npz`` with an ``arm`` metadata entry of format ``xcsf-arm-inverse-model``
(version 1: joint scale, hand scale, iterations, training info, the arm record). A forward-model
reader refuses it by name, and ``ArmInverseModel.load`` refuses a forward model by name.
"""
from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike

from tasks.learned.base import JOINT_SCALE_DEG, ArmModel
from tasks.learned.record import INVERSE_FORMAT, INVERSE_VERSION, ModelLoadError, check_arm_entry
from tasks.postures import normalise_posture
from xcsf import XCSF

__all__ = ["INVERSE_EPS0", "CONTEXTS", "ArmInverseModel", "direction_context", "hand_scale_of", "noise_floor"]

#: What an inverse model's conditions see: the posture alone (the default), or the posture and the
#: direction of the hand change (the issue's wording: "context: posture and the desired hand
#: direction"), the unit vector mapped to [0, 1]^d by ``direction_context``.
CONTEXTS = ("posture", "posture+direction")

#: XCSF's error threshold for the inverse model of the paper's arm, in target units (joint change /
#: 0.18 degrees): above the noise floor of the babbling samples (0.144, ``noise_floor``), which no
#: map can explain. Measured at 60k iterations (border 0.3 / 0.1 of the 78 tests, and the mean cosine
#: between the hand's and the wanted direction on 500 postures): eps0 0.1: 78 / 70, cos 0.941;
#: 0.15: 78 / 70, cos 0.972; 0.2 and 0.3 fit the maps worse (relative error to J^+ 0.68, 0.74 vs 0.41).
INVERSE_EPS0 = 0.15


def direction_context(hand_change: np.ndarray) -> np.ndarray:
    """The condition input of a hand change's direction: (u + 1) / 2 for the unit vector u, in
    [0, 1]^d; a zero change (no direction) gives the middle, 0.5."""
    h = np.asarray(hand_change, dtype=float)
    norm = np.linalg.norm(h, axis=-1, keepdims=True)
    unit = np.divide(h, norm, out=np.zeros_like(h), where=norm > 0)
    return (unit + 1.0) / 2.0


def hand_scale_of(reach: float) -> float:
    """The hand change the prediction input is divided by: ``radians(0.18) * reach`` (one babbling
    step of the whole arm at its longest lever), 0.0113 on the paper's arm."""
    return math.radians(JOINT_SCALE_DEG) * float(reach)


class ArmInverseModel(ArmModel):
    """A fitted XCSF inverse model of the arm (module docstring): ``xcsf`` (context = normalised
    posture, X = hand change / ``hand_scale``, y = joint change / ``joint_scale_deg``), the scales,
    ``info`` and ``arm_record`` as ``ArmForwardModel``'s."""

    FORMAT = INVERSE_FORMAT
    VERSION = INVERSE_VERSION
    MODEL_KIND = "inverse"

    def __init__(self, xcsf: XCSF, joint_scale_deg: float = JOINT_SCALE_DEG, info: dict | None = None,
                 arm_record: dict | None = None, *, hand_scale: float, context: str = "posture"):
        super().__init__(xcsf, joint_scale_deg, info, arm_record)
        if context not in CONTEXTS:
            raise ValueError(f"context must be one of {', '.join(CONTEXTS)}, got {context!r}")
        self.context = context
        if not (isinstance(hand_scale, (int, float)) and not isinstance(hand_scale, bool)
                and math.isfinite(hand_scale) and hand_scale > 0):
            raise ValueError(f"hand_scale must be a positive number (hand units), got {hand_scale!r}")
        self.hand_scale = float(hand_scale)
        # radians of joint change per hand unit = W * radians(joint scale) / hand scale
        self._to_maps = math.radians(self.joint_scale_deg) / self.hand_scale

    def training_sample(self, context, joint_change_deg, hand_change):
        """(hand change / ``hand_scale``, joint change / ``joint_scale_deg``, the condition input):
        joint change predicted from hand change; the condition input is the posture context, with
        ``context='posture+direction'`` followed by the hand change's ``direction_context``."""
        if self.context == "posture+direction":
            context = np.hstack([context, direction_context(hand_change)])
        return hand_change / self.hand_scale, joint_change_deg / self.joint_scale_deg, context

    def inverse_maps(self, posture_deg: ArrayLike, direction: ArrayLike | None = None
                     ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(B (M, n, d) in radians per hand unit, numerosity (M,), fitness (M,)) of the match set at a
        posture in degrees (checked as ``local_models`` checks it); a model with
        ``context='posture+direction'`` needs the wanted hand ``direction`` (d,), any length (others
        ignore it)."""
        if self.context == "posture":
            lm = self.local_models(posture_deg)
        else:
            if direction is None:
                raise ValueError("this inverse model's conditions see the wanted hand direction "
                                 "(context 'posture+direction'): give direction=goal - hand")
            d = _finite(direction, "direction")
            if d.shape != (self.hand_dims,):
                raise ValueError(f"direction must have shape ({self.hand_dims},), got {d.shape}")
            p = self._one_posture(posture_deg)
            lm = self.xcsf.local_models(np.concatenate([(p - self._ranges[:, 0]) / self._span,
                                                        direction_context(d)]))
        return lm["weights"][:, :, 1:] * self._to_maps, lm["numerosity"].astype(float), lm["fitness"]

    def inverse_maps_batch(self, postures_deg: ArrayLike, directions: ArrayLike | None = None
                           ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """``inverse_maps`` at each of k postures (k, n) in one compiled call of the matching (the
        wanted hand ``directions`` (k, d) for a model with ``context='posture+direction'``):
        (B (S, n, d), numerosity (S,), fitness (S,), offsets (k + 1,)), posture r's maps being rows
        ``offsets[r]:offsets[r + 1]``, each what ``inverse_maps`` gives there, to the bit."""
        p = self._postures(postures_deg)
        if p.ndim != 2:
            raise ValueError(f"postures_deg must have shape (k, {self._n}), got {p.shape}")
        if self.context == "posture":
            contexts = (p - self._low) / self._span
        else:
            if directions is None:
                raise ValueError("this inverse model's conditions see the wanted hand direction "
                                 "(context 'posture+direction'): give directions=goals - hands")
            d = _finite(directions, "directions")
            if d.shape != (len(p), self.hand_dims):
                raise ValueError(f"directions must have shape ({len(p)}, {self.hand_dims}), got {d.shape}")
            contexts = np.array([np.concatenate([(q - self._ranges[:, 0]) / self._span, direction_context(x)])
                                 for q, x in zip(p, d)]).reshape(len(p), -1)  # row by row, as inverse_maps
        lm = self.xcsf.local_models_batch(contexts)
        return (lm["weights"][:, :, 1:] * self._to_maps, lm["numerosity"].astype(float), lm["fitness"],
                lm["offsets"])

    def predict_joint_change(self, posture_deg: ArrayLike, hand_change: ArrayLike) -> np.ndarray:
        """XCSF's predicted joint change (k, n) in degrees for postures (k, n) and hand changes (k, d)."""
        p = self._postures(posture_deg).reshape(-1, self._n)
        x = _finite(hand_change, "hand_change")
        if x.ndim == 0 or x.shape[-1] != self.hand_dims or x.size != p.shape[0] * self.hand_dims:
            raise ValueError(f"hand_change must hold {self.hand_dims} coordinates per posture ({p.shape[0]} "
                             f"postures), got shape {x.shape}")
        x = x.reshape(-1, self.hand_dims)
        u, _y, context = self.training_sample(normalise_posture(p, self._ranges), np.zeros_like(p), x)
        return self.xcsf.predict(u, context=context) * self.joint_scale_deg

    def summary(self) -> dict:
        return {**super().summary(), "hand_scale": self.hand_scale}

    def record(self) -> dict:
        return {**super().record(), "hand_scale": self.hand_scale, "context": self.context}

    @staticmethod
    def _xcsf_shape(n, d, context="posture"):
        return d, n + (d if context == "posture+direction" else 0), n

    @classmethod
    def _read_entry(cls, path, model, entry):
        scale, info, record = check_arm_entry(entry, f"{path} (arm record)", cls.FORMAT, cls.VERSION)
        if entry.get("n_iter") != model.n_iter_:
            raise ModelLoadError(f"{path}: the arm record says {entry.get('n_iter')!r} iterations, "
                                 f"the model holds {model.n_iter_}")
        hand = entry.get("hand_scale")
        if not (isinstance(hand, (int, float)) and not isinstance(hand, bool) and math.isfinite(hand) and hand > 0):
            raise ModelLoadError(f"{path} (arm record): hand_scale must be a positive number, got {hand!r}")
        context = entry.get("context", "posture")
        if context not in CONTEXTS:
            raise ModelLoadError(f"{path} (arm record): context must be one of {', '.join(CONTEXTS)}, got {context!r}")
        return scale, info, record, {"hand_scale": float(hand), "context": context}


def _finite(x, name: str) -> np.ndarray:
    try:
        a = np.asarray(x, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be numbers, got {x!r}") from None
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{name} contains NaN or infinity: {a.tolist()}")
    return a


def noise_floor(joint_change_deg: np.ndarray, hand_change: np.ndarray, jacobians: np.ndarray,
                joint_scale_deg: float = JOINT_SCALE_DEG) -> float:
    """The mean absolute error (target units) of the best linear inverse, the pseudo-inverse of the
    true ``jacobians`` (k, d, n) per radian, on babbling samples: the part of each joint change that
    the hand change does not show (its null-space part), which no inverse model can predict."""
    best = np.degrees(np.einsum("kij,kj->ki", np.linalg.pinv(jacobians), hand_change))
    return float(np.mean(np.abs(best - joint_change_deg)) / joint_scale_deg)
