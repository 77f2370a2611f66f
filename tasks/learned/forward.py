"""An arm's forward model learned by XCSF (paper section 4, SPEC section 3): what XCSF sees and
the model's queries. How it is trained: ``tasks.training``; its file: ``tasks.learned.record``.

One training iteration = one fresh sample from the plant (``tasks.babbling.sample_training_data``):
a posture drawn uniformly inside the joint ranges shrunk by the train border, one joint moved by
U(-0.18, 0.18) degrees. For an arm of n joints and d hand dimensions (the paper's: 3 and 2) XCSF sees

- condition input (context): the posture normalised to [0, 1]^n over the joint ranges;
- prediction input: the joint change divided by ``JOINT_SCALE_DEG`` = 0.18 degrees, so it lies in
  [-1, 1]. Why: RLS starts every classifier with the gain ``rls_delta * I`` (1000 I), which acts as
  a prior weight variance and assumes inputs of order 1: a new classifier fits its first samples
  almost exactly only where ``rls_delta * |u|^2 >> 1`` (here up to 1000; raw degrees would give at
  most 32, and radians 0.01, so the weights would hardly move for hundreds of samples) and the
  offset x0 = 1 is on the same scale as the joint inputs;
- target: the hand's change (d coordinates), read from MuJoCo's ``hand`` site.

``ArmForwardModel.jacobians(posture_deg)`` turns the match set's linear models into d x n Jacobians
per RADIAN (what ``control.inverse`` expects): a classifier's weights ``W[:, 1:]`` are hand change
per 0.18 degrees of joint change, so ``J = W[:, 1:] / radians(0.18)``; the offset column ``W[:, 0]``
(ideally 0: no movement, no change) is not part of the Jacobian. ``posture_conditions()`` gives
the classifiers' conditions in the model's own posture frame, what a planner builds its graph from.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from tasks.learned.base import ArmModel
from tasks.learned.record import CONTEXT_RANGES_KEY, record_arm
from tasks.physics import ArmPhysics
from tasks.postures import normalise_posture
from xcsf._files import jsonable

__all__ = ["ArmForwardModel", "PostureConditions"]


@dataclass(frozen=True)
class PostureConditions:
    """The classifiers' conditions of a forward model whose centres lie inside the arm's joint
    ranges, in the model's normalised posture frame (the frame its conditions were made in).

    ``unit`` (M, n): the centres in the frame, [0, 1] over its ranges; ``postures_deg`` (M, n): the
    same centres as postures; ``stretch`` (M, n): the condition's half-widths in the frame; and
    ``rotation`` (M, n, n): its axes (the identity for axis-parallel conditions); ``interval``:
    the conditions are boxes (``stretch`` their half widths), not ellipsoids (x inside iff
    ``|diag(1/stretch) rotation^T (x - unit)| < 1``).
    """

    unit: np.ndarray
    postures_deg: np.ndarray
    stretch: np.ndarray
    rotation: np.ndarray
    interval: bool


class ArmForwardModel(ArmModel):
    """A fitted XCSF forward model of the arm plus the scaling of its prediction input.

    ``xcsf``: the estimator (context = normalised posture, X = joint change / ``joint_scale_deg``,
    y = hand change). ``info``: free-form training metadata (seed, train border, plant mode, ...).
    ``arm_record``: the arm it learns (``record_arm``; default the paper's arm).
    """

    def training_sample(self, context: np.ndarray, joint_change_deg: np.ndarray,
                        hand_change: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(joint change / ``joint_scale_deg``, hand change, the posture context as it is): hand change
        predicted from joint change.

        Parameters
        ----------
        context : numpy.ndarray
            Normalised postures (k, n): XCSF's condition input.
        joint_change_deg : numpy.ndarray
            Joint changes (k, n), degrees.
        hand_change : numpy.ndarray
            Hand changes (k, d).

        Returns
        -------
        x : numpy.ndarray
            Prediction input (k, n).
        y : numpy.ndarray
            Targets (k, d).
        context : numpy.ndarray
            Condition input (k, n), ``context`` itself.
        """
        return joint_change_deg / self.joint_scale_deg, hand_change, context

    def jacobians(self, posture_deg: ArrayLike) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(J (M, d, n) per RADIAN, numerosity (M,), fitness (M,)) of the match set at a posture.

        M is 0 only for an empty population (XCSF falls back to the closest classifiers when none
        matches); the controllers raise ``NoLocalModel`` then.

        Parameters
        ----------
        posture_deg : ArrayLike
            One posture (n,), degrees.

        Returns
        -------
        J : numpy.ndarray
            (M, d, n) Jacobians, hand change per radian.
        numerosity : numpy.ndarray
            (M,) floats.
        fitness : numpy.ndarray
            (M,).

        Raises
        ------
        ValueError
            Not n finite angles, or an angle outside the model's ranges (``MODEL_RANGE_SLACK_DEG``).
        NotFittedError
            The model is untrained.
        """
        lm = self.local_models(posture_deg)
        w = lm["weights"]
        return (w[:, :, 1:] * self._per_radian, lm["numerosity"].astype(float), lm["fitness"])

    def jacobians_batch(self, postures_deg: ArrayLike) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """``jacobians`` at each of k postures (k, n) in one call: (J (S, d, n), numerosity (S,),
        fitness (S,), offsets (k + 1,)), posture r's match set being ``offsets[r]:offsets[r + 1]``.

        Parameters
        ----------
        postures_deg : ArrayLike
            Postures (k, n), degrees.

        Returns
        -------
        J : numpy.ndarray
            (S, d, n) Jacobians per radian, the match sets concatenated.
        numerosity : numpy.ndarray
            (S,) floats.
        fitness : numpy.ndarray
            (S,).
        offsets : numpy.ndarray
            (k + 1,) int64.

        Raises
        ------
        ValueError
            Not (k, n) finite angles, or an angle outside the model's ranges.
        NotFittedError
            The model is untrained.
        """
        p = self._postures(postures_deg)
        if p.ndim != 2:
            raise ValueError(f"postures_deg must have shape (k, {self._n}), got {p.shape}")
        lm = self.xcsf.local_models_batch((p - self._low) / self._span)
        w = lm["weights"]
        return (w[:, :, 1:] * self._per_radian, lm["numerosity"].astype(float), lm["fitness"], lm["offsets"])

    def predict_hand_change(self, posture_deg: ArrayLike, joint_change_deg: ArrayLike) -> np.ndarray:
        """XCSF's predicted hand change (k, d) for postures (k, n) and joint changes (k, n), degrees.

        Parameters
        ----------
        posture_deg : ArrayLike
            Postures (k, n) or one (n,), degrees.
        joint_change_deg : ArrayLike
            Joint changes, one per posture, degrees.

        Returns
        -------
        numpy.ndarray
            (k, d) hand changes.

        Raises
        ------
        ValueError
            Postures as ``jacobians`` refuses them, or joint changes that are not n numbers per posture.
        NotFittedError
            The model is untrained.
        """
        n = self._n
        p = self._postures(posture_deg).reshape(-1, n)
        try:
            u = np.asarray(joint_change_deg, dtype=float)
        except (TypeError, ValueError):
            raise ValueError(f"joint_change_deg must be joint changes in degrees, got {joint_change_deg!r}") from None
        if u.ndim == 0 or u.shape[-1] != n or u.size != p.size:
            raise ValueError(f"joint_change_deg must hold {n} joint changes per posture ({p.shape[0]} "
                             f"postures), got shape {u.shape}")
        u = u.reshape(-1, n)
        return self.xcsf.predict(u / self.joint_scale_deg, context=self.context(p))

    def context(self, postures_deg: ArrayLike) -> np.ndarray:
        """XCSF's condition input for postures (k, n) in degrees: normalised over the model's frame
        (the arm's ranges, or ``CONTEXT_RANGES_KEY`` where the record has it).

        Parameters
        ----------
        postures_deg : ArrayLike
            Postures (..., n), degrees (not checked).

        Returns
        -------
        numpy.ndarray
            The same shape, [0, 1] over the frame's ranges.
        """
        return normalise_posture(postures_deg, self._frame)

    def learn(self, postures_deg: ArrayLike, joint_changes_deg: ArrayLike, hand_changes: ArrayLike) -> np.ndarray:
        """XCSF learns from movements: from each posture (k, n), the joint change made (k, n,
        degrees) and the hand change observed (k, d), in order, scaled as training scales its samples
        (the context ``context``, the change over ``joint_scale_deg``); returns the online errors
        (per movement, the prediction's mean absolute error before learning from it). For learning
        while acting (``tasks.adapt``).

        Parameters
        ----------
        postures_deg : ArrayLike
            Postures (k, n), degrees, each before its movement.
        joint_changes_deg : ArrayLike
            The joint changes made (k, n), degrees.
        hand_changes : ArrayLike
            The hand changes observed (k, d).

        Returns
        -------
        numpy.ndarray
            (k,) online errors.

        Raises
        ------
        ValueError
            Postures as ``jacobians`` refuses them, changes of other shapes, or changes not finite.
        """
        p = self._postures(postures_deg).reshape(-1, self._n)
        u = np.asarray(joint_changes_deg, dtype=float)
        h = np.asarray(hand_changes, dtype=float)
        if u.shape != p.shape or h.shape != (p.shape[0], self.hand_dims):
            raise ValueError(f"learn takes k postures and joint changes (k, {self._n}) and hand changes "
                             f"(k, {self.hand_dims}), got {p.shape}, {u.shape} and {h.shape}")
        if not (np.isfinite(u).all() and np.isfinite(h).all()):
            raise ValueError("learn: joint and hand changes must be finite")
        x, y, context = self.training_sample(self.context(p), u, h)
        return self.xcsf.partial_fit(x, y, context=context).train_errors_

    def posture_conditions(self) -> PostureConditions:
        """The conditions of the classifiers whose centres lie inside the arm's joint ranges, in the
        model's own posture frame (``PostureConditions``; after a carry-over to a body with
        narrower ranges that frame is the original body's, ``CONTEXT_RANGES_KEY``).

        Returns
        -------
        PostureConditions

        Raises
        ------
        NotFittedError
            The model is untrained.
        """
        c = self.xcsf.classifiers()
        scale = np.asarray(self.xcsf.condition_scale_, dtype=float)
        unit = np.asarray(self.xcsf.condition_low_, dtype=float) + c["center"] * scale
        low_u = (self._ranges[:, 0] - self._low) / self._span  # the arm's ranges in the frame: 0 and 1
        high_u = (self._ranges[:, 1] - self._low) / self._span  # exactly where the two are the same
        inside = np.all((unit >= low_u) & (unit <= high_u), axis=1)
        unit = unit[inside]
        return PostureConditions(unit, self._low + unit * self._span, c["stretch"][inside] * scale,
                                 c["rotation"][inside], self.xcsf.condition == "interval")

    def for_changed_body(self, physics: ArmPhysics, note: dict | None = None) -> "ArmForwardModel":
        """A copy of this model (its XCSF copied) that records the changed body of ``physics``: the
        same joints and hand space, another file, other limbs, ranges within this model's frame.
        Its conditions keep this model's frame (``CONTEXT_RANGES_KEY`` where the ranges differ), so
        every classifier still covers the postures it covered. ``note`` goes to ``info['adapted']``.

        Parameters
        ----------
        physics : ArmPhysics
            The changed body.
        note : dict, optional
            What the change was (kept in ``info['adapted']``).

        Returns
        -------
        ArmForwardModel
            The copy; this model is not changed.

        Raises
        ------
        ValueError
            Other joints or hand space, or a range wider than this model's frame.
        """
        spec = physics.spec
        if tuple(spec.joint_names) != self.joint_names or spec.hand_dims != self.hand_dims:
            raise ValueError(f"a changed body keeps its joints and hand space: the model is of "
                             f"{self.describe_arm()}, the body is {spec.describe()}")
        record = record_arm(physics)
        frame = self._frame
        ranges = np.asarray(record["ranges_deg"], dtype=float)
        if np.any(ranges[:, 0] < frame[:, 0] - 1e-9) or np.any(ranges[:, 1] > frame[:, 1] + 1e-9):
            raise ValueError(f"the changed body's ranges {np.round(ranges, 6).tolist()} reach outside the "
                             f"model's {np.round(frame, 6).tolist()}: a changed body may narrow a range, not widen it")
        if not np.allclose(ranges, frame, rtol=0, atol=1e-6):
            record[CONTEXT_RANGES_KEY] = frame.tolist()
        info = {**self.info, "adapted": {"from": jsonable(self.arm_record), **(note or {})}}
        return ArmForwardModel(copy.deepcopy(self.xcsf), self.joint_scale_deg, info, record)
