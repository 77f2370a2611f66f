"""An arm's forward model learned by XCSF (paper section 4, SPEC section 3): the model, its queries
and its file. How it is trained: ``tasks.training``.

One training iteration = one fresh sample from the plant (``tasks.arm.sample_training_data``): a
posture drawn uniformly inside the joint ranges shrunk by the train border, one joint moved by
U(-0.18, 0.18) degrees. For an arm of n joints and d hand dimensions (the paper's: 3 and 2) XCSF sees

- condition input (context): the posture normalised to [0, 1]^n over the joint ranges;
- prediction input: the joint change divided by ``JOINT_SCALE_DEG`` = 0.18 degrees, so it lies in
  [-1, 1]. Why: RLS starts every classifier with the gain ``rls_delta * I`` (1000 I), which acts as
  a prior weight variance and assumes inputs of order 1: a new classifier fits its first samples
  almost exactly only where ``rls_delta * |u|^2 >> 1`` (here up to 1000; raw degrees would give at
  most 32, and radians 0.01, so the weights would hardly move for hundreds of samples) and the
  offset x0 = 1 is on the same scale as the joint inputs;
- target: the hand's change (d coordinates), read from MuJoCo's ``hand`` site.

``ArmForwardModel`` keeps the XCSF together with that scale and the arm it was trained on (joint
names, ranges, hand space, the MJCF file: ``record_arm``). Its ``jacobians(posture_deg)`` turns the
match set's linear models into d x n Jacobians per RADIAN (what ``control.inverse`` expects): a
classifier's weights ``W[:, 1:]`` are hand change per 0.18 degrees of joint change, so
``J = W[:, 1:] / radians(0.18)``; the offset column ``W[:, 0]`` (ideally 0: no movement, no change)
is not part of the Jacobian.

Model files: one file, the XCSF's own ``.npz`` (``xcsf.io``), whose header's ``metadata`` holds an
``arm`` entry (format ``xcsf-arm-forward-model``, version 2: the joint scale, the iteration count,
how the model was trained and the arm record; version 1 files, which have no arm record, are models
of the paper's arm) covered by the file's digest, so scale, record and population are
written in one atomic rename and cannot come from different runs or be edited unnoticed. Models
of the earlier two-file layout (``<file>`` plus a JSON sidecar ``<file>.arm.json``) still load, after
checking that the sidecar belongs to its model (iteration count and the recorded XCSF parameters):
a sidecar of another run is refused by name. Loading refuses a missing or corrupt file or sidecar
with a ``ModelLoadError`` that says what is wrong.
"""

from __future__ import annotations

import json
import logging
import math
import os
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike

from tasks import arm
from tasks.arm_spec import ArmSpec
from xcsf import XCSF, ModelFileError
from xcsf.io import record_problem
from xcsf._files import jsonable, unique_keys_hook

__all__ = [
    "JOINT_SCALE_DEG",
    "RANGE_SLACK_DEG",
    "ModelLoadError",
    "ArmModel",
    "ArmForwardModel",
    "read_arm_file",
    "file_kind",
    "wrong_kind_message",
    "record_arm",
    "sidecar_path",
    "jacobian_field",
]

log = logging.getLogger(__name__)

#: Joint changes are divided by this before XCSF sees them (the largest training change, degrees).
JOINT_SCALE_DEG = arm.MAX_TRAINING_CHANGE_DEG
#: Postures up to this far (degrees) outside the joint ranges are accepted by the model's
#: ``local_models``/``jacobians``/``predict_hand_change`` (servo overshoot, round-off) and used as
#: they are; farther out they are refused with a ValueError naming the joint.
RANGE_SLACK_DEG = 0.01

SIDECAR_FORMAT = "xcsf-arm-forward-model"
SIDECAR_VERSION = 2
#: The format of an inverse model's arm entry (``tasks.inverse_model``): recognised here so that a
#: forward-model reader refuses such a file by name.
INVERSE_FORMAT = "xcsf-arm-inverse-model"
#: The key of the arm's entry in the model file's metadata.
METADATA_KEY = "arm"
#: The suffix of the two-file layout's sidecar (read, never written); ``save`` refuses model
#: names ending in it.
SIDECAR_SUFFIX = ".arm.json"
#: Joint scales (degrees) a model file may hold: the training change is 0.18; values outside
#: these bounds are an edited or damaged file (1e-300 would make every command stall).
JOINT_SCALE_BOUNDS = (1e-6, 180.0)
#: The sidecar's ``info`` entries that must agree with the XCSF parameters of its model.
_CHECKED_INFO = ("n_max", "eps0", "compaction_iteration")
#: The arm record's optional entry of the ranges (n, 2), degrees, over which postures are normalised
#: for XCSF's conditions, where they differ from the arm's joint ranges: a model that learned one
#: body and was carried over to a body with narrower ranges (``ArmForwardModel.for_changed_body``)
#: keeps the frame its classifiers were made in. Absent: the arm's ranges.
CONTEXT_RANGES_KEY = "context_ranges_deg"


class ModelLoadError(ValueError):
    """A forward-model file (or its sidecar) that is missing, corrupt or not an arm model."""


def sidecar_path(path: str | os.PathLike) -> Path:
    """Where the JSON sidecar of the model file ``path`` lives: ``<path>.arm.json``."""
    path = Path(path)
    return path.with_name(path.name + SIDECAR_SUFFIX)


def _check_scale(scale, where: str) -> float:
    lo, hi = JOINT_SCALE_BOUNDS
    if not (isinstance(scale, (int, float)) and not isinstance(scale, bool)
            and math.isfinite(scale) and lo <= scale <= hi):
        raise ModelLoadError(f"{where}: joint_scale_deg must be a positive number of degrees in "
                             f"[{lo:g}, {hi:g}], got {scale!r}")
    return float(scale)


def _check_arm_meta(meta, where: str, fmt: str = SIDECAR_FORMAT,
                    newest: int = SIDECAR_VERSION) -> tuple[float, dict, dict]:
    """(joint scale, info, arm record) of an arm entry (of format ``fmt``) or sidecar, or
    ModelLoadError naming ``where`` (a forward model's version 1 has no arm record: the paper's arm)."""
    what = "an arm inverse-model record" if fmt == INVERSE_FORMAT else "an arm forward-model record"
    problem = record_problem(meta, fmt, newest, what)
    if problem:
        raise ModelLoadError(f"{where} {problem}")
    scale = _check_scale(meta.get("joint_scale_deg"), where)
    info = meta.get("info") if isinstance(meta.get("info"), dict) else {}
    record = meta.get("arm") if meta.get("version", 1) >= 2 or fmt != SIDECAR_FORMAT else PAPER_ARM
    return scale, info, _check_arm_record(record, where)


def record_arm(physics: arm.ArmPhysics) -> dict:
    """What a model file records of the arm it was trained on: the MJCF file (its name for a shipped
    arm, found again through the package; else its absolute path), joint names, ranges (degrees, as
    the controllers and the posture normalisation use them: ``arm.control_ranges``), hand dims."""
    spec = physics.spec
    path = Path(spec.path).resolve()
    shipped = arm.model_path(path.name)
    file = path.name if shipped.is_file() and shipped.resolve() == path else str(path)
    return {"file": file, "joint_names": list(spec.joint_names),
            "ranges_deg": arm.control_ranges(physics).tolist(), "hand_dims": spec.hand_dims}


#: The arm record of the paper's arm (models written before arms were files hold none).
PAPER_ARM = {"file": arm.MODEL_PATH.name, "joint_names": list(arm.JOINT_NAMES),
             "ranges_deg": arm.JOINT_RANGES_DEG.tolist(), "hand_dims": 2}


def _check_arm_record(record, where: str) -> dict:
    try:
        names = record["joint_names"]
        ranges = np.asarray(record["ranges_deg"], dtype=float)
        ok = (isinstance(record["file"], str) and record["hand_dims"] in (2, 3) and len(names) >= 1
              and all(isinstance(n, str) for n in names) and ranges.shape == (len(names), 2)
              and np.all(np.isfinite(ranges)) and np.all(ranges[:, 1] > ranges[:, 0]))
        if ok and CONTEXT_RANGES_KEY in record:  # a model adapted to a changed body (tasks.adapt)
            frame = np.asarray(record[CONTEXT_RANGES_KEY], dtype=float)
            ok = (frame.shape == ranges.shape and np.all(np.isfinite(frame)) and np.all(frame[:, 1] > frame[:, 0]))
    except (KeyError, TypeError, ValueError):
        ok = False
    if not ok:
        raise ModelLoadError(f"{where}: its arm record is damaged (needs file, joint_names, ranges_deg of "
                             f"[low, high] per joint, hand_dims 2 or 3; {CONTEXT_RANGES_KEY}, where there, "
                             f"[low, high] per joint), got {record!r}")
    return record


class ArmModel:
    """What every learned model of an arm shares: the XCSF, the joint scale of its inputs or outputs,
    the arm it was trained on (``arm_record``), the posture checks, the shortcuts and the file.

    Subclasses say what XCSF maps (``training_sample``: the forward model hand change from joint
    change, ``tasks.inverse_model.ArmInverseModel`` the reverse), which file record they write
    (``FORMAT``, ``VERSION``) and how their own entries of it are read (``_from_file``).
    """

    #: the ``format`` of the file's arm record and its newest version
    FORMAT = SIDECAR_FORMAT
    VERSION = SIDECAR_VERSION
    #: what the commands call the model kind ('forward' or 'inverse')
    KIND = "forward"

    def __init__(self, xcsf: XCSF, joint_scale_deg: float = JOINT_SCALE_DEG, info: dict | None = None,
                 arm_record: dict | None = None):
        if not (isinstance(joint_scale_deg, (int, float)) and math.isfinite(joint_scale_deg)
                and joint_scale_deg > 0):
            raise ValueError(f"joint_scale_deg must be a positive number, got {joint_scale_deg!r}")
        self.xcsf = xcsf
        self.joint_scale_deg = float(joint_scale_deg)
        self.info = dict(info or {})
        self.arm_record = _check_arm_record(PAPER_ARM if arm_record is None else arm_record, "the arm record")
        self.joint_names = tuple(self.arm_record["joint_names"])
        self.hand_dims = int(self.arm_record["hand_dims"])
        self._n = len(self.joint_names)
        self._ranges = np.asarray(self.arm_record["ranges_deg"], dtype=float)
        #: the frame of XCSF's condition input (``CONTEXT_RANGES_KEY``): low ends and widths
        self._frame = np.asarray(self.arm_record.get(CONTEXT_RANGES_KEY, self._ranges), dtype=float)
        self._low, self._span = self._frame[:, 0].copy(), self._frame[:, 1] - self._frame[:, 0]
        self._low_slack = (self._ranges[:, 0] - RANGE_SLACK_DEG).tolist()
        self._high_slack = (self._ranges[:, 1] + RANGE_SLACK_DEG).tolist()
        # hand change per radian = W / (joint_scale in radians)
        self._per_radian = 1.0 / math.radians(self.joint_scale_deg)

    # -- the arm
    @property
    def n_joints(self) -> int:
        return self._n

    def arm_path(self) -> Path | None:
        """The arm's MJCF file as recorded: a shipped arm through the package, another by its path;
        None if that file is gone (give the arm explicitly then)."""
        file = Path(self.arm_record["file"])
        path = arm.model_path(file.name) if not file.is_absolute() else file
        return path if path.is_file() else None

    def describe_arm(self) -> str:
        return (f"{Path(self.arm_record['file']).name} ({self._n} joints: {', '.join(self.joint_names)}; "
                f"{'planar' if self.hand_dims == 2 else '3-D'} hand)")

    def check_arm(self, spec: ArmSpec) -> None:
        """ValueError unless ``spec`` has the joints (names, ranges within 1e-6 degrees) and the hand
        space this model was trained on."""
        same = (tuple(spec.joint_names) == self.joint_names and spec.hand_dims == self.hand_dims
                and np.allclose(spec.ranges_deg, self._ranges, rtol=0, atol=1e-6))
        if not same:
            raise ValueError(f"the model was trained on {self.describe_arm()} with ranges "
                             f"{np.round(self._ranges, 6).tolist()}, but the arm is {spec.describe()} with "
                             f"ranges {np.round(spec.ranges_deg, 6).tolist()}: train a model on this arm")

    # -- learned model
    def _postures(self, posture_deg, name: str = "posture_deg") -> np.ndarray:
        """``posture_deg`` as floats (..., n), or ValueError naming the problem: not numbers, not n
        angles per posture, NaN/infinity, or an angle more than ``RANGE_SLACK_DEG`` outside the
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
        lo = self._ranges[:, 0] - RANGE_SLACK_DEG
        hi = self._ranges[:, 1] + RANGE_SLACK_DEG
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
        joint ranges (see ``RANGE_SLACK_DEG``), NaN, or not n angles raises ValueError."""
        p = self._one_posture(posture_deg)
        return self.xcsf.local_models((p - self._low) / self._span)  # = arm.normalise_posture

    def training_sample(self, context: np.ndarray, joint_change_deg: np.ndarray,
                        hand_change: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(prediction input, target, condition input) that XCSF learns from babbling samples
        (context, joint change, hand change) of ``tasks.arm.sample_training_data``."""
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
        kind = file_kind(entry)
        if kind != cls.KIND:
            raise ModelLoadError(wrong_kind_message(path, kind, cls.KIND))
        scale, info, record, extra = cls._read_entry(path, model, entry)
        n, d = len(record["joint_names"]), record["hand_dims"]
        need = cls._xcsf_shape(n, d, **({"context": extra["context"]} if "context" in extra else {}))
        if not getattr(model, "separated_", False) or (model.n_features_in_, model.n_context_,
                                                       model.n_outputs_) != need:
            raise ModelLoadError(f"{path} is an XCSF model but not an arm {cls.KIND} model of its arm "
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
            return (*_legacy_sidecar(path, model), {})
        scale, info, record = _check_arm_meta(entry, f"{path} (arm record)", cls.FORMAT, cls.VERSION)
        if entry.get("n_iter") != model.n_iter_:
            raise ModelLoadError(f"{path}: the arm record says {entry.get('n_iter')!r} iterations, "
                                 f"the model holds {model.n_iter_}")
        return scale, info, record, {}


def read_arm_file(path: Path) -> tuple[XCSF, dict | None]:
    """(the XCSF, the arm entry of its metadata or None) of the model file ``path``, or
    ``ModelLoadError`` naming what is wrong with the file (missing, a folder, not an .npz, corrupt)."""
    if path.is_dir():
        raise ModelLoadError(f"model file {path} is a folder, not a model file")
    if not path.exists():
        raise ModelLoadError(f"model file {path} does not exist")
    if not path.is_file():
        raise ModelLoadError(f"model file {path} is not a regular file")
    try:
        with open(path, "rb") as fh:
            magic = fh.read(4)
    except OSError as e:
        raise ModelLoadError(f"cannot read model file {path}: {e}") from None
    if magic != b"PK\x03\x04":  # .npz files are zip archives
        raise ModelLoadError(f"{path} is not an XCSF model file (not an .npz archive)")
    try:
        model, metadata = XCSF.load(path, with_metadata=True)
    except ModelFileError as e:
        raise ModelLoadError(str(e)) from None
    except OSError as e:
        raise ModelLoadError(str(e)) from None
    return model, (metadata or {}).get(METADATA_KEY)


def file_kind(entry: object) -> str:
    """'inverse' for an inverse model's arm entry, else 'forward' (a forward model's entry, the
    two-file layout's missing one, or a damaged one, which the forward reader names)."""
    return "inverse" if isinstance(entry, dict) and entry.get("format") == INVERSE_FORMAT else "forward"


def wrong_kind_message(path: str | os.PathLike, found: str, wanted: str) -> str:
    """Why a model of kind ``found`` cannot serve where one of kind ``wanted`` is needed."""
    if found == "inverse":
        return (f"{path} is an inverse model (joint change from hand change, 'xcsf-arm train --inverse'): "
                "only the method inverse-xcsf uses it; the methods on a forward model (zero, transpose, "
                "pinv) need a model from 'xcsf-arm train' without --inverse")
    return (f"{path} is a forward model (hand change from joint change): the method inverse-xcsf needs an "
            "inverse model ('xcsf-arm train --inverse')")


class ArmForwardModel(ArmModel):
    """A fitted XCSF forward model of the arm plus the scaling of its prediction input.

    ``xcsf``: the estimator (context = normalised posture, X = joint change / ``joint_scale_deg``,
    y = hand change). ``info``: free-form training metadata (seed, train border, plant mode, ...).
    ``arm_record``: the arm it learns (``record_arm``; default the paper's arm).
    """

    def training_sample(self, context: np.ndarray, joint_change_deg: np.ndarray,
                        hand_change: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(joint change / ``joint_scale_deg``, hand change, the posture context as it is): hand change
        predicted from joint change."""
        return joint_change_deg / self.joint_scale_deg, hand_change, context

    def jacobians(self, posture_deg: ArrayLike) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(J (M, d, n) per RADIAN, numerosity (M,), fitness (M,)) of the match set at a posture.

        M is 0 only for an empty population (XCSF falls back to the closest classifiers when none
        matches); the controllers raise ``NoLocalModel`` then.
        """
        lm = self.local_models(posture_deg)
        w = lm["weights"]
        return (w[:, :, 1:] * self._per_radian, lm["numerosity"].astype(float), lm["fitness"])

    def jacobians_batch(self, postures_deg: ArrayLike) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """``jacobians`` at each of k postures (k, n) in one call: (J (S, d, n), numerosity (S,),
        fitness (S,), offsets (k + 1,)), posture r's match set being ``offsets[r]:offsets[r + 1]``."""
        p = self._postures(postures_deg)
        if p.ndim != 2:
            raise ValueError(f"postures_deg must have shape (k, {self._n}), got {p.shape}")
        lm = self.xcsf.local_models_batch((p - self._low) / self._span)
        w = lm["weights"]
        return (w[:, :, 1:] * self._per_radian, lm["numerosity"].astype(float), lm["fitness"], lm["offsets"])

    def predict_hand_change(self, posture_deg: ArrayLike, joint_change_deg: ArrayLike) -> np.ndarray:
        """XCSF's predicted hand change (k, d) for postures (k, n) and joint changes (k, n), degrees."""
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
        (the arm's ranges, or ``CONTEXT_RANGES_KEY`` where the record has it)."""
        return arm.normalise_posture(postures_deg, self._frame)

    def learn(self, postures_deg: ArrayLike, joint_changes_deg: ArrayLike, hand_changes: ArrayLike) -> np.ndarray:
        """XCSF learns from movements: from each posture (k, n), the joint change made (k, n,
        degrees) and the hand change observed (k, d), in order, scaled as training scales its samples
        (the context ``context``, the change over ``joint_scale_deg``); returns the online errors
        (per movement, the prediction's mean absolute error before learning from it). For learning
        while acting (``tasks.adapt``)."""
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

    def for_changed_body(self, physics: arm.ArmPhysics, note: dict | None = None) -> "ArmForwardModel":
        """A copy of this model (its XCSF copied) that records the changed body of ``physics``: the
        same joints and hand space, another file, other limbs, ranges within this model's frame.
        Its conditions keep this model's frame (``CONTEXT_RANGES_KEY`` where the ranges differ), so
        every classifier still covers the postures it covered. ``note`` goes to ``info['adapted']``."""
        import copy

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


def _legacy_sidecar(path: Path, model: XCSF) -> tuple[float, dict, dict]:
    """(scale, info, arm record) from the sidecar of a two-file model, after checking it belongs to ``model``."""
    side = sidecar_path(path)
    if not side.is_file():
        raise ModelLoadError(f"model file {path} holds no arm record and has no sidecar {side.name} "
                             "(write models with 'xcsf-arm train' or ArmForwardModel.save)")
    try:
        meta = json.loads(side.read_text(), object_pairs_hook=unique_keys_hook(side))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as e:
        raise ModelLoadError(f"{side}: not a readable JSON sidecar: {e}") from None
    except ValueError as e:
        raise ModelLoadError(str(e)) from None
    scale, info, record = _check_arm_meta(meta, str(side))
    n_iter = meta.get("n_iter")
    if n_iter is not None and n_iter != model.n_iter_:
        raise ModelLoadError(f"sidecar {side} does not belong to model file {path}: it records {n_iter!r} "
                             f"iterations, the model holds {model.n_iter_} (the two files come from "
                             "different runs; train again)")
    for key in _CHECKED_INFO:
        if key in info and info[key] != getattr(model, key):
            raise ModelLoadError(f"sidecar {side} does not belong to model file {path}: it records "
                                 f"{key}={info[key]!r}, the model has {key}={getattr(model, key)!r} "
                                 "(the two files come from different runs; train again)")
    return scale, info, record


def jacobian_field(model: ArmForwardModel, n: int = 7, wrist_deg: float | None = None,
                   border: float = 0.1) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    """The learned and the true local Jacobians over an n x n grid of shoulder x elbow postures inside
    the ranges shrunk by ``border``, the wrist at ``wrist_deg`` (default: the centre of its range), for
    ``tasks.plots.arm.plot_jacobian_field``: (hands (n*n, 2), learned (n*n, 2, 3), true (n*n, 2, 3),
    wrist_deg). Learned: the match set's fitness-weighted mean (what XCSF's system prediction uses),
    NaN where no classifier matches; true: the analytic Jacobian. Both per radian."""
    record = getattr(model, "arm_record", PAPER_ARM)  # anything with jacobians(); an ArmForwardModel says
    if record["file"] != PAPER_ARM["file"] or len(record["joint_names"]) != 3:
        raise ValueError(f"jacobian_field draws the paper's arm (shoulder x elbow grid); the model is of "
                         f"{Path(record['file']).name}")
    border = float(border)
    if not 0.0 <= border < 0.5:
        raise ValueError(f"border must be a fraction in [0, 0.5), got {border:g}")
    lo, hi = arm.shrink_ranges(border).T
    wrist = float(np.mean(arm.JOINT_RANGES_DEG[2])) if wrist_deg is None else float(wrist_deg)
    sh, el = np.meshgrid(np.linspace(lo[0], hi[0], n), np.linspace(lo[1], hi[1], n), indexing="ij")
    postures = np.stack([sh.ravel(), el.ravel(), np.full(sh.size, wrist)], axis=1)
    learned = np.empty((len(postures), 2, 3))
    for i, p in enumerate(postures):
        J, _num, fit = (np.asarray(x, dtype=float) for x in model.jacobians(p))
        if len(J) == 0:
            learned[i] = np.nan
            continue
        w = fit if np.sum(fit) > 0 else np.ones(len(J))
        learned[i] = np.einsum("m,mij->ij", w / w.sum(), J)
    return arm.joint_positions(postures)[:, 3], learned, arm.analytic_jacobian(postures), wrist
