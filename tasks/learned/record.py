"""The file of an arm's learned model: its arm record, how it is read, and the messages of a file
that is missing, corrupt or of the other model kind.

A model file is the XCSF's own ``.npz`` (``xcsf.io``), whose header's ``metadata`` holds an ``arm``
entry covered by the file's digest, so scale, record and population are written in one atomic
rename and cannot come from different runs or be edited unnoticed:

- a forward model's entry, format ``xcsf-arm-forward-model`` version 2: the joint scale, the
  iteration count, how the model was trained (``info``) and the arm record (version 1 files, which
  have no arm record, are models of the paper's arm);
- an inverse model's entry, format ``xcsf-arm-inverse-model`` version 1: the same plus the hand
  scale and what its conditions see (``context``).

The arm record (``record_arm``) names the arm's MJCF file (a shipped arm by its file name, found
again through the package; another by its absolute path), joint names, ranges (degrees, as the
controllers and the posture normalisation use them), hand dims and, for a model carried over to a
body with narrower ranges, the frame of its conditions (``CONTEXT_RANGES_KEY``).

Models of the earlier two-file layout (``<file>`` plus a JSON sidecar ``<file>.arm.json``) still
load, after checking that the sidecar belongs to its model (iteration count and the recorded XCSF
parameters): a sidecar of another run is refused by name. Every refusal is a ``ModelLoadError`` (a
ValueError) that names the file and what is wrong.
"""

from __future__ import annotations

import json
import math
import os
from pathlib import Path

import numpy as np

from tasks import paper_arm
from tasks.arm_spec import ArmFileError, ArmSpec
from tasks.arms import arm_name_of, named_arm
from tasks.physics import ArmPhysics, control_ranges
from tasks.reach_tests import SUCCESS_RADIUS
from xcsf import XCSF, ModelFileError
from xcsf._files import unique_keys_hook
from xcsf.io import record_problem

__all__ = [
    "FORWARD_FORMAT",
    "FORWARD_VERSION",
    "INVERSE_FORMAT",
    "INVERSE_VERSION",
    "METADATA_KEY",
    "SIDECAR_SUFFIX",
    "CONTEXT_RANGES_KEY",
    "PAPER_ARM",
    "ModelLoadError",
    "record_arm",
    "arm_of_record",
    "check_arm_record",
    "check_arm_entry",
    "read_arm_file",
    "kind_of_entry",
    "wrong_kind_message",
    "sidecar_path",
    "legacy_sidecar",
]

#: The format of a forward model's arm entry, and its newest version.
FORWARD_FORMAT = "xcsf-arm-forward-model"
FORWARD_VERSION = 2
#: The format of an inverse model's arm entry, and its newest version.
INVERSE_FORMAT = "xcsf-arm-inverse-model"
INVERSE_VERSION = 1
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


def check_arm_entry(meta, where: str, fmt: str = FORWARD_FORMAT,
                    newest: int = FORWARD_VERSION) -> tuple[float, dict, dict]:
    """(joint scale, info, arm record) of an arm entry (of format ``fmt``) or sidecar, or
    ModelLoadError naming ``where`` (a forward model's version 1 has no arm record: the paper's arm)."""
    what = "an arm inverse-model record" if fmt == INVERSE_FORMAT else "an arm forward-model record"
    problem = record_problem(meta, fmt, newest, what)
    if problem:
        raise ModelLoadError(f"{where} {problem}")
    scale = _check_scale(meta.get("joint_scale_deg"), where)
    info = meta.get("info") if isinstance(meta.get("info"), dict) else {}
    record = meta.get("arm") if meta.get("version", 1) >= 2 or fmt != FORWARD_FORMAT else PAPER_ARM
    return scale, info, check_arm_record(record, where)


def record_arm(physics: ArmPhysics) -> dict:
    """What a model file records of the arm it was trained on: the MJCF file (its name for a shipped
    arm, found again through the package; else its absolute path), joint names, ranges (degrees, as
    the controllers and the posture normalisation use them: ``control_ranges``), hand dims, and the
    arm's set-up (optional entries, read by ``arm_of_record`` and checked by a model's
    ``check_arm``): the hand point, the file's digest, the goals' coordinates, the success radius and
    the choices the arm was read with (hand, joints, ranges as given)."""
    spec = physics.spec
    return {"file": arm_name_of(spec.path), "joint_names": list(spec.joint_names),
            "ranges_deg": control_ranges(physics).tolist(), "hand_dims": spec.hand_dims,
            "hand": {"kind": spec.hand.kind, "name": spec.hand.name}, "digest": spec.digest,
            "goals": spec.goal_names(), "success_radius": spec.scaled(SUCCESS_RADIUS),
            "choices": {"hand": spec.chosen_hand,
                        "joints": None if spec.chosen_joints is None else list(spec.chosen_joints),
                        "joint_ranges": {k: list(v) for k, v in spec.joint_ranges}}}


def arm_of_record(record: dict) -> ArmSpec | None:
    """The arm a record names, read again from its file with the recorded choices; None where the
    file is not there (a shipped arm is found through the package, another by its path)."""
    try:
        path = named_arm(record["file"])[0]
    except ArmFileError:
        return None
    choices = record.get("choices") or {}
    ranges = {k: tuple(v) for k, v in (choices.get("joint_ranges") or {}).items()}
    return ArmSpec.from_mjcf(path, hand=choices.get("hand"), joints=choices.get("joints"), joint_ranges=ranges)


#: The arm record of the paper's arm (models written before arms were files hold none).
PAPER_ARM = {"file": paper_arm.MODEL_PATH.name, "joint_names": list(paper_arm.JOINT_NAMES),
             "ranges_deg": paper_arm.JOINT_RANGES_DEG.tolist(), "hand_dims": 2}


def check_arm_record(record, where: str) -> dict:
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


def kind_of_entry(entry: object) -> str:
    """The model kind of a file's arm entry: 'inverse' for an inverse model's, else 'forward' (a
    forward model's entry, the two-file layout's missing one, or a damaged one, which the forward
    reader names)."""
    return "inverse" if isinstance(entry, dict) and entry.get("format") == INVERSE_FORMAT else "forward"


def wrong_kind_message(path: str | os.PathLike, found: str, wanted: str) -> str:
    """Why a model of kind ``found`` cannot serve where one of kind ``wanted`` is needed."""
    if found == "inverse":
        return (f"{path} is an inverse model (joint change from hand change, 'xcsf-arm train --inverse'): "
                "only the method inverse-xcsf uses it; the methods on a forward model (zero, transpose, "
                "pinv) need a model from 'xcsf-arm train' without --inverse")
    return (f"{path} is a forward model (hand change from joint change): the method inverse-xcsf needs an "
            "inverse model ('xcsf-arm train --inverse')")


def legacy_sidecar(path: Path, model: XCSF) -> tuple[float, dict, dict]:
    """(scale, info, arm record) from the sidecar of a two-file model, after checking it belongs to ``model``."""
    side = sidecar_path(path)
    if not side.is_file():
        raise ModelLoadError(f"model file {path} holds no arm record and has no sidecar {side.name} "
                             "(write models with 'xcsf-arm train' or the model's save)")
    try:
        meta = json.loads(side.read_text(), object_pairs_hook=unique_keys_hook(side))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as e:
        raise ModelLoadError(f"{side}: not a readable JSON sidecar: {e}") from None
    except ValueError as e:
        raise ModelLoadError(str(e)) from None
    scale, info, record = check_arm_entry(meta, str(side))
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


