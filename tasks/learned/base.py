"""What every learned model of an arm shares (``ArmModel``): the XCSF, the joint scale of its
inputs or outputs, the arm it was trained on (its record, ``tasks.learned.record``), the posture
checks, the shortcuts and the file. The kinds: ``tasks.learned.forward`` (hand change from joint
change, the paper's) and ``tasks.learned.inverse`` (the reverse).
"""

from __future__ import annotations

import logging
import math
import os
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike

from tasks.arm_spec import ArmFileError, ArmSpec
from tasks.arms import find_arm
from tasks.babbling import MAX_TRAINING_CHANGE_DEG
from tasks.learned.record import (
    CONTEXT_RANGES_KEY,
    FORWARD_FORMAT,
    FORWARD_VERSION,
    METADATA_KEY,
    PAPER_ARM,
    SIDECAR_SUFFIX,
    ModelLoadError,
    arm_of_record,
    check_arm_entry,
    check_arm_record,
    kind_of_entry,
    legacy_sidecar,
    read_arm_file,
    sidecar_path,
    wrong_kind_message,
)
from xcsf import XCSF
from xcsf._files import jsonable

__all__ = ["JOINT_SCALE_DEG", "MODEL_RANGE_SLACK_DEG", "ArmModel"]

log = logging.getLogger(__name__)

#: Joint changes are divided by this before XCSF sees them (the largest training change, degrees).
JOINT_SCALE_DEG = MAX_TRAINING_CHANGE_DEG
#: Postures up to this far (degrees) outside the joint ranges are accepted by the model's
#: ``local_models``/``jacobians``/``predict_hand_change`` (servo overshoot, round-off) and used as
#: they are; farther out they are refused with a ValueError naming the joint.
MODEL_RANGE_SLACK_DEG = 0.01


class ArmModel:
    """What every learned model of an arm shares: the XCSF, the joint scale of its inputs or outputs,
    the arm it was trained on (``arm_record``), the posture checks, the shortcuts and the file.

    Subclasses say what XCSF maps (``training_sample``: the forward model hand change from joint
    change, ``tasks.learned.inverse.ArmInverseModel`` the reverse), which file record they write
    (``FORMAT``, ``VERSION``) and how their own entries of it are read (``_from_file``).
    """

    #: the ``format`` of the file's arm record and its newest version
    FORMAT = FORWARD_FORMAT
    VERSION = FORWARD_VERSION
    #: what the commands call the model kind ('forward' or 'inverse')
    MODEL_KIND = "forward"

    def __init__(self, xcsf: XCSF, joint_scale_deg: float = JOINT_SCALE_DEG, info: dict | None = None,
                 arm_record: dict | None = None):
        if not (isinstance(joint_scale_deg, (int, float)) and math.isfinite(joint_scale_deg)
                and joint_scale_deg > 0):
            raise ValueError(f"joint_scale_deg must be a positive number, got {joint_scale_deg!r}")
        self.xcsf = xcsf
        self.joint_scale_deg = float(joint_scale_deg)
        self.info = dict(info or {})
        self.arm_record = check_arm_record(PAPER_ARM if arm_record is None else arm_record, "the arm record")
        self.joint_names = tuple(self.arm_record["joint_names"])
        self.hand_dims = int(self.arm_record["hand_dims"])
        self._n = len(self.joint_names)
        self._ranges = np.asarray(self.arm_record["ranges_deg"], dtype=float)
        #: the frame of XCSF's condition input (``CONTEXT_RANGES_KEY``): low ends and widths
        self._frame = np.asarray(self.arm_record.get(CONTEXT_RANGES_KEY, self._ranges), dtype=float)
        self._low, self._span = self._frame[:, 0].copy(), self._frame[:, 1] - self._frame[:, 0]
        self._low_slack = (self._ranges[:, 0] - MODEL_RANGE_SLACK_DEG).tolist()
        self._high_slack = (self._ranges[:, 1] + MODEL_RANGE_SLACK_DEG).tolist()
        # hand change per radian = W / (joint_scale in radians)
        self._per_radian = 1.0 / math.radians(self.joint_scale_deg)

    # -- the arm
    @property
    def n_joints(self) -> int:
        return self._n

    def arm_path(self) -> Path | None:
        """The arm's MJCF file as recorded: a shipped arm through the package, another project's
        through its package, another by its path; None if that file is gone (give the arm then)."""
        try:
            return find_arm(self.arm_record["file"])
        except ArmFileError:
            return None

    def arm(self) -> ArmSpec | None:
        """The arm this model was trained on, read again from its file with the recorded choices
        (hand, joints, ranges) and checked against the record; None where the file is gone."""
        spec = arm_of_record(self.arm_record)
        if spec is not None:
            self.check_arm(spec)
        return spec

    def describe_arm(self) -> str:
        hand = self.arm_record.get("hand")
        point = "" if not hand or (hand["kind"], hand["name"]) == ("site", "hand") else \
            f"; hand: {hand['kind']} {hand['name']!r}"
        space = f"planar hand {self.arm_record.get('goals', '')}".rstrip() if self.hand_dims == 2 else "3-D hand"
        return f"{Path(self.arm_record['file']).name} ({self._n} joints: {', '.join(self.joint_names)}; {space}{point})"

    def check_arm(self, spec: ArmSpec) -> None:
        """ValueError unless ``spec`` is the arm this model was trained on: its joints (names, ranges
        within 1e-6 degrees), hand space and, where the record has them, hand point and file contents."""
        same = (tuple(spec.joint_names) == self.joint_names and spec.hand_dims == self.hand_dims
                and np.allclose(spec.ranges_deg, self._ranges, rtol=0, atol=1e-6))
        if not same:
            raise ValueError(f"the model was trained on {self.describe_arm()} with ranges "
                             f"{np.round(self._ranges, 6).tolist()}, but the arm is {spec.describe()} with "
                             f"ranges {np.round(spec.ranges_deg, 6).tolist()}: train a model on this arm")
        hand = self.arm_record.get("hand")
        if hand and (hand["kind"], hand["name"]) != (spec.hand.kind, spec.hand.name):
            raise ValueError(f"the model was trained with the hand at {hand['kind']} {hand['name']!r}, but the arm "
                             f"{spec.path.name} has its hand at {spec.hand}: give the same --hand, or train again")
        digest = self.arm_record.get("digest")
        same_file = Path(spec.path).name == Path(self.arm_record["file"]).name
        if digest and spec.digest and digest != spec.digest and same_file:
            raise ValueError(f"the arm file {spec.path} has changed since the model was trained on it (its contents "
                             f"differ from the recorded ones): train again, or give the file it was trained on")

    # -- learned model
    def _postures(self, posture_deg, name: str = "posture_deg") -> np.ndarray:
        """``posture_deg`` as floats (..., n), or ValueError naming the problem: not numbers, not n
        angles per posture, NaN/infinity, or an angle more than ``MODEL_RANGE_SLACK_DEG`` outside the
        model's joint ranges. Accepted values are returned unchanged (not clipped)."""
        try:
            p = np.asarray(posture_deg, dtype=float)
        except (TypeError, ValueError):
            raise ValueError(f"{name} must be joint angles in degrees, got {posture_deg!r}") from None
        if p.ndim == 0 or p.shape[-1] != self._n:
            raise ValueError(f"{name} must hold {self._n} joint angles ({', '.join(self.joint_names)} in "
                             f"degrees) per posture, got shape {p.shape}")
        if not np.all(np.isfinite(p)):
            raise ValueError(f"{name} contains NaN or infinity: {p.tolist()}")
        lo = self._ranges[:, 0] - MODEL_RANGE_SLACK_DEG
        hi = self._ranges[:, 1] + MODEL_RANGE_SLACK_DEG
        bad = np.argwhere((p < lo) | (p > hi))
        if bad.size:
            j = int(bad[0][-1])
            raise ValueError(f"{name}: {self.joint_names[j]} angle {p[tuple(bad[0])]:g} degrees is outside "
                             f"the model's range [{self._ranges[j, 0]:g}, {self._ranges[j, 1]:g}]")
        return p

    def _one_posture(self, posture_deg) -> np.ndarray:
        """One posture as floats (n,) (the checks of ``_postures``); a float array of n angles inside
        the ranges, what a control loop passes every step, is checked on Python floats (1 us, not 10)."""
        if (type(posture_deg) is np.ndarray and posture_deg.dtype == np.float64
                and posture_deg.shape == (self._n,)):
            values = posture_deg.tolist()
            if all(lo <= v <= hi for v, lo, hi in zip(values, self._low_slack, self._high_slack)):
                return posture_deg  # NaN fails the comparisons and takes the checked path
        p = self._postures(posture_deg)
        if p.size != self._n:
            raise ValueError(f"posture_deg must be one posture ({self._n} joint angles), got shape {p.shape}")
        return p.reshape(self._n)

    def local_models(self, posture_deg: ArrayLike) -> dict:
        """The XCSF match set at a posture (degrees): see ``XCSF.local_models``. A posture outside the
        joint ranges (see ``MODEL_RANGE_SLACK_DEG``), NaN, or not n angles raises ValueError."""
        p = self._one_posture(posture_deg)
        return self.xcsf.local_models((p - self._low) / self._span)  # = normalise_posture

    def training_sample(self, context: np.ndarray, joint_change_deg: np.ndarray,
                        hand_change: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(prediction input, target, condition input) that XCSF learns from babbling samples
        (context, joint change, hand change) of ``tasks.babbling.sample_training_data``."""
        raise NotImplementedError  # pragma: no cover - abstract

    # -- shortcuts
    @property
    def n_iter(self) -> int:
        return int(self.xcsf.n_iter_)

    @property
    def n_macro(self) -> int:
        return int(self.xcsf.n_macro_)

    @property
    def n_micro(self) -> int:
        return int(self.xcsf.n_micro_)

    def summary(self) -> dict:
        return {**self.xcsf.summary(), "joint_scale_deg": self.joint_scale_deg}

    # -- files
    def record(self) -> dict:
        """The arm's entry of the model file's metadata: format, version, joint scale, iterations,
        training info, the arm record."""
        return {"format": self.FORMAT, "version": self.VERSION,
                "joint_scale_deg": self.joint_scale_deg, "n_iter": self.n_iter,
                "info": jsonable(self.info), "arm": jsonable(self.arm_record)}

    def save(self, path: str | os.PathLike) -> None:
        """Writes the model to ``path``: one XCSF model file holding the arm's record (one atomic
        rename). A two-file layout's sidecar left at ``<path>.arm.json`` is removed afterwards (it
        described an older model). Names ending in ``.arm.json`` are refused."""
        path = Path(path)
        if path.name.endswith(SIDECAR_SUFFIX):
            raise ValueError(f"cannot save model {path}: names ending in {SIDECAR_SUFFIX} are "
                             "another model's sidecar; give another file name")
        self.xcsf.save(path, metadata={METADATA_KEY: self.record()})
        side = sidecar_path(path)
        try:
            if side.is_file() and not side.is_symlink():
                side.unlink()
                log.info("removed %s: the sidecar of the model %s replaced", side, path)
        except OSError:
            pass

    @classmethod
    def load(cls, path: str | os.PathLike):
        """Reads a model of this kind written by ``save`` (a forward model also from the two-file
        layout); ``ModelLoadError`` naming the problem otherwise, a model of the other kind
        (forward / inverse) included."""
        path = Path(path)
        model, entry = read_arm_file(path)
        kind = kind_of_entry(entry)
        if kind != cls.MODEL_KIND:
            raise ModelLoadError(wrong_kind_message(path, kind, cls.MODEL_KIND))
        scale, info, record, extra = cls._read_entry(path, model, entry)
        n, d = len(record["joint_names"]), record["hand_dims"]
        need = cls._xcsf_shape(n, d, **({"context": extra["context"]} if "context" in extra else {}))
        if not getattr(model, "separated_", False) or (model.n_features_in_, model.n_context_,
                                                       model.n_outputs_) != need:
            raise ModelLoadError(f"{path} is an XCSF model but not an arm {cls.MODEL_KIND} model of its arm "
                                 f"{Path(record['file']).name} (needs context {need[1]}, prediction input "
                                 f"{need[0]}, outputs {need[2]})")
        return cls(model, scale, info, record, **extra)

    @staticmethod
    def _xcsf_shape(n: int, d: int) -> tuple[int, int, int]:
        """(prediction inputs, context inputs, outputs) of this kind's XCSF for n joints and d hand dims
        (an inverse model's also for its ``context``)."""
        return n, n, d

    @classmethod
    def _read_entry(cls, path: Path, model: XCSF, entry) -> tuple[float, dict, dict, dict]:
        """(joint scale, info, arm record, more constructor keywords) from the file's arm entry."""
        if entry is None:
            return (*legacy_sidecar(path, model), {})
        scale, info, record = check_arm_entry(entry, f"{path} (arm record)", cls.FORMAT, cls.VERSION)
        if entry.get("n_iter") != model.n_iter_:
            raise ModelLoadError(f"{path}: the arm record says {entry.get('n_iter')!r} iterations, "
                                 f"the model holds {model.n_iter_}")
        return scale, info, record, {}
