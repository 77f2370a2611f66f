"""Learning the arm's forward model with XCSF (paper section 4, SPEC section 3).

One training iteration = one fresh sample from the plant (``tasks.arm.sample_training_data``): a
posture drawn uniformly inside the joint ranges shrunk by the train border, one joint moved by
U(-0.18, 0.18) degrees. XCSF sees

- condition input (context): the posture normalised to [0, 1]^3 over the joint ranges;
- prediction input: the joint change divided by ``JOINT_SCALE_DEG`` = 0.18 degrees, so it lies in
  [-1, 1]. Why: RLS starts every classifier with the gain ``rls_delta * I`` (1000 I), which acts as
  a prior weight variance and assumes inputs of order 1: a new classifier fits its first samples
  almost exactly only where ``rls_delta * |u|^2 >> 1`` (here up to 1000; raw degrees would give at
  most 32, and radians 0.01, so the weights would hardly move for hundreds of samples) and the
  offset x0 = 1 is on the same scale as the joint inputs;
- target: the hand's change (dx, dy), read from MuJoCo's ``hand`` site.

``ArmForwardModel`` keeps the XCSF together with that scale. Its ``jacobians(posture_deg)`` turns the
match set's linear models into 2x3 Jacobians per RADIAN (what ``control.inverse`` expects): a
classifier's weights ``W[:, 1:]`` are hand change per 0.18 degrees of joint change, so
``J = W[:, 1:] / radians(0.18)``; the offset column ``W[:, 0]`` (ideally 0: no movement, no change)
is not part of the Jacobian.

Model files: one file, the XCSF's own ``.npz`` (``xcsf.io``), whose header's ``metadata`` holds an
``arm`` entry (format ``xcsf-arm-forward-model``, version 1: the joint scale, the iteration count and
how the model was trained) covered by the file's digest, so scale, record and population are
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
from typing import Callable

import numpy as np
from numpy.typing import ArrayLike

from tasks import arm
from xcsf import XCSF, ModelFileError
from xcsf.io import record_problem
from xcsf._files import jsonable

__all__ = [
    "JOINT_SCALE_DEG",
    "DEFAULT_CHUNK",
    "RANGE_SLACK_DEG",
    "ModelLoadError",
    "ArmForwardModel",
    "train_arm_model",
    "make_arm_model",
    "sample_rng",
    "continue_training",
    "prediction_error",
    "sidecar_path",
]

log = logging.getLogger(__name__)

#: ``callback(model, iteration, train_errors)`` of the training loops.
Callback = Callable[["ArmForwardModel", int, np.ndarray], None]

#: Joint changes are divided by this before XCSF sees them (the largest training change, degrees).
JOINT_SCALE_DEG = arm.MAX_TRAINING_CHANGE_DEG
#: Samples generated at once while training (memory stays a few hundred kB).
DEFAULT_CHUNK = 1000
#: Postures up to this far (degrees) outside the joint ranges are accepted by the model's
#: ``local_models``/``jacobians``/``predict_hand_change`` (servo overshoot, round-off) and used as
#: they are; farther out they are refused with a ValueError naming the joint.
RANGE_SLACK_DEG = 0.01

SIDECAR_FORMAT = "xcsf-arm-forward-model"
SIDECAR_VERSION = 1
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


def _check_arm_meta(meta, where: str) -> tuple[float, dict]:
    """(joint scale, info) of an arm entry or sidecar, or ModelLoadError naming ``where``."""
    problem = record_problem(meta, SIDECAR_FORMAT, SIDECAR_VERSION, "an arm forward-model record")
    if problem:
        raise ModelLoadError(f"{where} {problem}")
    scale = _check_scale(meta.get("joint_scale_deg"), where)
    info = meta.get("info") if isinstance(meta.get("info"), dict) else {}
    return scale, info


class ArmForwardModel:
    """A fitted XCSF forward model of the arm plus the scaling of its prediction input.

    ``xcsf``: the estimator (context = normalised posture, X = joint change / ``joint_scale_deg``,
    y = hand change). ``info``: free-form training metadata (seed, train border, plant mode, ...),
    saved in the sidecar.
    """

    def __init__(self, xcsf: XCSF, joint_scale_deg: float = JOINT_SCALE_DEG, info: dict | None = None):
        if not (isinstance(joint_scale_deg, (int, float)) and math.isfinite(joint_scale_deg)
                and joint_scale_deg > 0):
            raise ValueError(f"joint_scale_deg must be a positive number, got {joint_scale_deg!r}")
        self.xcsf = xcsf
        self.joint_scale_deg = float(joint_scale_deg)
        self.info = dict(info or {})
        self._ranges = arm.JOINT_RANGES_DEG
        self._span = self._ranges[:, 1] - self._ranges[:, 0]
        self._low_slack = (self._ranges[:, 0] - RANGE_SLACK_DEG).tolist()
        self._high_slack = (self._ranges[:, 1] + RANGE_SLACK_DEG).tolist()
        # hand change per radian = W / (joint_scale in radians)
        self._per_radian = 1.0 / math.radians(self.joint_scale_deg)

    # -- learned model
    def _postures(self, posture_deg, name: str = "posture_deg") -> np.ndarray:
        """``posture_deg`` as floats (..., 3), or ValueError naming the problem: not numbers, not 3
        angles per posture, NaN/infinity, or an angle more than ``RANGE_SLACK_DEG`` outside the
        model's joint ranges. Accepted values are returned unchanged (not clipped)."""
        try:
            p = np.asarray(posture_deg, dtype=float)
        except (TypeError, ValueError):
            raise ValueError(f"{name} must be joint angles in degrees, got {posture_deg!r}") from None
        if p.ndim == 0 or p.shape[-1] != 3:
            raise ValueError(f"{name} must hold 3 joint angles (shoulder, elbow, wrist in degrees) per "
                             f"posture, got shape {p.shape}")
        if not np.all(np.isfinite(p)):
            raise ValueError(f"{name} contains NaN or infinity: {p.tolist()}")
        lo = self._ranges[:, 0] - RANGE_SLACK_DEG
        hi = self._ranges[:, 1] + RANGE_SLACK_DEG
        bad = np.argwhere((p < lo) | (p > hi))
        if bad.size:
            j = int(bad[0][-1])
            raise ValueError(f"{name}: {arm.JOINT_NAMES[j]} angle {p[tuple(bad[0])]:g} degrees is outside "
                             f"the model's range [{self._ranges[j, 0]:g}, {self._ranges[j, 1]:g}]")
        return p

    def _one_posture(self, posture_deg) -> np.ndarray:
        """One posture as floats (3,) (the checks of ``_postures``); a float array of 3 angles inside
        the ranges, what a control loop passes every step, is checked on Python floats (1 us, not 10)."""
        if type(posture_deg) is np.ndarray and posture_deg.dtype == np.float64 and posture_deg.shape == (3,):
            values = posture_deg.tolist()
            if all(lo <= v <= hi for v, lo, hi in zip(values, self._low_slack, self._high_slack)):
                return posture_deg  # NaN fails the comparisons and takes the checked path
        p = self._postures(posture_deg)
        if p.size != 3:
            raise ValueError(f"posture_deg must be one posture (3 joint angles), got shape {p.shape}")
        return p.reshape(3)

    def local_models(self, posture_deg: ArrayLike) -> dict:
        """The XCSF match set at a posture (degrees): see ``XCSF.local_models``. A posture outside the
        joint ranges (see ``RANGE_SLACK_DEG``), NaN, or not 3 angles raises ValueError."""
        p = self._one_posture(posture_deg)
        return self.xcsf.local_models((p - self._ranges[:, 0]) / self._span)  # = arm.normalise_posture

    def jacobians(self, posture_deg: ArrayLike) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(J (M, 2, 3) per RADIAN, numerosity (M,), fitness (M,)) of the match set at a posture.

        M is 0 only for an empty population (XCSF falls back to the closest classifiers when none
        matches); the controllers raise ``NoLocalModel`` then.
        """
        lm = self.local_models(posture_deg)
        w = lm["weights"]
        return (w[:, :, 1:] * self._per_radian, lm["numerosity"].astype(float), lm["fitness"])

    def jacobians_batch(self, postures_deg: ArrayLike) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """``jacobians`` at each of n postures (n, 3) in one call: (J (S, 2, 3), numerosity (S,),
        fitness (S,), offsets (n + 1,)), posture r's match set being ``offsets[r]:offsets[r + 1]``."""
        p = self._postures(postures_deg)
        if p.ndim != 2:
            raise ValueError(f"postures_deg must have shape (n, 3), got {p.shape}")
        lm = self.xcsf.local_models_batch((p - self._ranges[:, 0]) / self._span)
        w = lm["weights"]
        return (w[:, :, 1:] * self._per_radian, lm["numerosity"].astype(float), lm["fitness"], lm["offsets"])

    def predict_hand_change(self, posture_deg: ArrayLike, joint_change_deg: ArrayLike) -> np.ndarray:
        """XCSF's predicted hand change (n, 2) for postures (n, 3) and joint changes (n, 3), degrees."""
        p = self._postures(posture_deg).reshape(-1, 3)
        try:
            u = np.asarray(joint_change_deg, dtype=float)
        except (TypeError, ValueError):
            raise ValueError(f"joint_change_deg must be joint changes in degrees, got {joint_change_deg!r}") from None
        if u.ndim == 0 or u.shape[-1] != 3 or u.size != p.size:
            raise ValueError(f"joint_change_deg must hold 3 joint changes per posture ({p.shape[0]} "
                             f"postures), got shape {u.shape}")
        u = u.reshape(-1, 3)
        return self.xcsf.predict(u / self.joint_scale_deg, context=arm.normalise_posture(p, self._ranges))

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
        training info."""
        return {"format": SIDECAR_FORMAT, "version": SIDECAR_VERSION,
                "joint_scale_deg": self.joint_scale_deg, "n_iter": self.n_iter,
                "info": jsonable(self.info)}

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
    def load(cls, path: str | os.PathLike) -> "ArmForwardModel":
        """Reads a model written by ``save`` (or a two-file model with its sidecar);
        ``ModelLoadError`` naming the problem otherwise."""
        path = Path(path)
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
        if not getattr(model, "separated_", False) or (model.n_features_in_, model.n_context_,
                                                       model.n_outputs_) != (3, 3, 2):
            raise ModelLoadError(f"{path} is an XCSF model but not an arm forward model (needs context 3, "
                                 "prediction input 3, outputs 2)")
        entry = (metadata or {}).get(METADATA_KEY)
        if entry is not None:
            scale, info = _check_arm_meta(entry, f"{path} (arm record)")
            if entry.get("n_iter") != model.n_iter_:
                raise ModelLoadError(f"{path}: the arm record says {entry.get('n_iter')!r} iterations, "
                                     f"the model holds {model.n_iter_}")
            return cls(model, scale, info)
        return cls(model, *_legacy_sidecar(path, model))


def _legacy_sidecar(path: Path, model: XCSF) -> tuple[float, dict]:
    """(scale, info) from the sidecar of a two-file model, after checking it belongs to ``model``."""
    side = sidecar_path(path)
    if not side.is_file():
        raise ModelLoadError(f"model file {path} holds no arm record and has no sidecar {side.name} "
                             "(write models with 'xcsf-arm train' or ArmForwardModel.save)")
    try:
        meta = json.loads(side.read_text(), object_pairs_hook=_unique_keys(side))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as e:
        raise ModelLoadError(f"{side}: not a readable JSON sidecar: {e}") from None
    except ValueError as e:
        raise ModelLoadError(str(e)) from None
    scale, info = _check_arm_meta(meta, str(side))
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
    return scale, info


def _unique_keys(where):
    def hook(pairs):
        keys = [k for k, _ in pairs]
        dup = sorted({k for k in keys if keys.count(k) > 1})
        if dup:
            raise ValueError(f"{where}: duplicate key {dup[0]!r} in a JSON object")
        return dict(pairs)
    return hook


# --------------------------------------------------------------------------------------------------
# training


def _check_border(name, b):
    b = float(b)
    if not 0.0 <= b < 0.5:
        raise ValueError(f"{name} must be a fraction in [0, 0.5), got {b:g}")
    return b


def _plant(plant_mode):
    if plant_mode == "kinematic":
        return None  # sample_training_data's cached kinematic plant (fast path)
    if plant_mode == "dynamic":
        return arm.Plant("dynamic")
    raise ValueError(f"plant_mode must be one of {arm.PLANT_MODES}, got {plant_mode!r}")


def _partial_fit(est: XCSF, x, y, ctx) -> np.ndarray:
    """``est.partial_fit(x, y, context=ctx)``, returning XCSF's online errors: per sample, the mean
    absolute error of the system prediction before learning from it (what Figure 4 plots)."""
    return est.partial_fit(x, y, context=ctx).train_errors_


def continue_training(model: ArmForwardModel, n_iter: int, rng: np.random.Generator,
                      train_border: float = 0.1, plant_mode: str = "kinematic", progress: bool = False,
                      callback: Callback | None = None, callback_every: int = 1000,
                      chunk: int = DEFAULT_CHUNK) -> ArmForwardModel:
    """``n_iter`` more iterations, one fresh sample each (drawn from ``rng``), on ``model``.

    ``callback(model, iteration, train_errors)`` runs after every ``callback_every`` iterations
    (counted on the model's global counter) and at the end, ``train_errors`` being the system
    prediction's errors on the samples of that stretch before learning from them.

    Samples are drawn in blocks that end at global multiples of ``chunk`` (and at callback
    boundaries): with the defaults, training 20k iterations at once, or in stretches of 10k, with or
    without a callback every 1000, sees the same samples and gives the same model.
    """
    return _train(model, n_iter, rng, train_border, plant_mode, progress, callback, callback_every, chunk)


def _train(model: ArmForwardModel, n_iter: int, rng: np.random.Generator, train_border: float,
           plant_mode: str, progress: bool, callback, callback_every: int, chunk: int,
           checkpoint=None, checkpoint_every: int = 10_000, run: dict | None = None,
           pending: list | None = None) -> ArmForwardModel:
    """``continue_training``; with ``checkpoint``, also writes a checkpoint (``run`` + position +
    the sample generator's state) at the first block end at or after every multiple of
    ``checkpoint_every`` and at the end. Checkpoints fall on block ends only, so the resumed run
    draws the very blocks of an uninterrupted one."""
    n_iter = int(n_iter)
    if n_iter < 0:
        raise ValueError(f"n_iter must be >= 0, got {n_iter}")
    if int(callback_every) < 1:
        raise ValueError(f"callback_every must be >= 1, got {callback_every}")
    train_border = _check_border("train_border", train_border)
    plant = _plant(plant_mode)
    chunk = max(1, int(chunk))
    bar = None
    if progress:
        from tqdm.auto import tqdm
        bar = tqdm(total=n_iter, unit="it", desc="XCSF arm", smoothing=0.1)
    est = model.xcsf
    pending = list(pending or [])
    done = 0
    last_checkpoint = int(getattr(est, "n_iter_", 0))
    try:
        while done < n_iter:
            t = int(getattr(est, "n_iter_", 0))
            # Stretches end at global multiples of ``chunk`` (so the samples drawn do not depend on
            # how the training is split into calls, as long as the calls end on such multiples) and
            # at callback boundaries (so callbacks see exact iterations).
            n = min(chunk - t % chunk, n_iter - done)
            if callback is not None:
                n = min(n, callback_every - (t % callback_every))
            ctx, change, hand = arm.sample_training_data(n, train_border, rng, plant=plant)
            errors = _partial_fit(est, change / model.joint_scale_deg, hand, ctx)
            if callback is not None:
                pending.append(errors)
            done += n
            if bar is not None:
                bar.update(n)
                bar.set_postfix(macro=est.n_macro_, refresh=False)
            if callback is not None and (est.n_iter_ % callback_every == 0 or done == n_iter):
                callback(model, int(est.n_iter_), np.concatenate(pending))
                pending = []
            t = int(est.n_iter_)
            if checkpoint is not None and (t // checkpoint_every > last_checkpoint // checkpoint_every
                                           or done == n_iter):
                _write_checkpoint(checkpoint, model, rng, run, pending)
                last_checkpoint = t
    finally:
        if bar is not None:
            bar.close()
    return model


CHECKPOINT_KIND = "tasks.forward_model.train_arm_model"


def _write_checkpoint(path, model: ArmForwardModel, rng, run, pending) -> None:
    from xcsf.checkpoint import rng_state, save_checkpoint

    state = {**run, "position": model.n_iter, "sample_rng": rng_state(rng),
             "joint_scale_deg": model.joint_scale_deg, "info": jsonable(model.info)}
    save_checkpoint(path, model.xcsf, state,
                    {"pending_errors": np.concatenate(pending) if pending else np.zeros(0)})
    log.info("checkpoint: iteration %d written to %s", model.n_iter, path)


def sample_rng(seed: int) -> np.random.Generator:
    """The generator of a run's training samples: ``default_rng([seed, 0])``."""
    return np.random.default_rng([int(seed), 0])


def make_arm_model(seed: int, train_border: float = 0.1, n_max: int = 6400, eps0: float = 1e-4,
                   compaction_iteration: int | None = None, plant_mode: str = "kinematic",
                   **xcsf_kwargs) -> ArmForwardModel:
    """An untrained forward model: XCSF seeded with ``default_rng([seed, 1])``, ``info`` filled in."""
    seed = int(seed)
    if seed < 0:
        raise ValueError(f"seed must be >= 0, got {seed}")
    _check_border("train_border", train_border)
    _plant(plant_mode)
    if compaction_iteration is not None and int(compaction_iteration) < 0:
        raise ValueError(f"compaction_iteration must be None or >= 0, got {compaction_iteration}")
    est = XCSF(n_max=n_max, eps0=eps0, compaction_iteration=compaction_iteration,
               random_state=np.random.default_rng([seed, 1]), **xcsf_kwargs)
    info = {"seed": seed, "train_border": float(train_border), "plant_mode": plant_mode, "n_max": n_max,
            "eps0": eps0, "compaction_iteration": compaction_iteration, **xcsf_kwargs}
    return ArmForwardModel(est, JOINT_SCALE_DEG, info)


def train_arm_model(n_iter: int, seed: int, train_border: float = 0.1, n_max: int = 6400, eps0: float = 1e-4,
                    compaction_iteration: int | None = None, plant_mode: str = "kinematic",
                    progress: bool = False, callback: Callback | None = None, callback_every: int = 1000,
                    chunk: int = DEFAULT_CHUNK, checkpoint: str | os.PathLike | None = None,
                    checkpoint_every: int = 10_000, resume: bool = False,
                    on_resume: Callable[[int], None] | None = None, **xcsf_kwargs) -> ArmForwardModel:
    """Trains a forward model from scratch for ``n_iter`` iterations (one fresh sample each).

    ``seed`` seeds both the sample stream (``sample_rng``: ``default_rng([seed, 0])``) and XCSF
    (``default_rng([seed, 1])``), so a seed fixes the run. Other keywords go to ``XCSF`` (its defaults are SPEC's; ``eps0`` is the
    arm's 0.0001). ``callback(model, iteration, train_errors)``: see ``continue_training``.

    ``checkpoint``: a file that receives a checkpoint (``xcsf.checkpoint``: the XCSF model, the
    sample generator's state, the position and this call's configuration) at the first block end
    (a multiple of ``chunk``) at or after every multiple of ``checkpoint_every`` iterations, and at
    the end, each time atomically. ``resume=True`` with an existing checkpoint continues from it
    (after checking it was written by a call with the same arguments: ``CheckpointMismatch``
    otherwise); the final model is bit for bit the one of an uninterrupted run. Callbacks of the
    stretches finished before the checkpoint are not called again; ``on_resume(iteration)`` is
    called once the checkpoint has been read and checked.
    """
    n_iter = int(n_iter)
    if n_iter < 0:
        raise ValueError(f"n_iter must be >= 0, got {n_iter}")
    train_border = _check_border("train_border", train_border)
    seed = int(seed)
    if checkpoint is None and resume:
        raise ValueError("resume=True needs checkpoint=<file>")
    if checkpoint is not None:
        if isinstance(checkpoint_every, bool) or int(checkpoint_every) != checkpoint_every or checkpoint_every < 1:
            raise ValueError(f"checkpoint_every must be an integer >= 1, got {checkpoint_every!r}")
        checkpoint_every = int(checkpoint_every)
        directory = Path(checkpoint).parent
        if not directory.is_dir():
            raise FileNotFoundError(f"cannot write checkpoints: folder {directory} does not exist")
    model = make_arm_model(seed, train_border, n_max, eps0, compaction_iteration, plant_mode, **xcsf_kwargs)
    rng = sample_rng(seed)
    run = {"kind": CHECKPOINT_KIND,
           "config": jsonable({"n_iter": n_iter, "seed": seed, "train_border": train_border, "n_max": n_max,
                                "eps0": eps0, "compaction_iteration": compaction_iteration,
                                "plant_mode": plant_mode, "chunk": max(1, int(chunk)),
                                "callback_every": int(callback_every) if callback is not None else None,
                                "xcsf_kwargs": xcsf_kwargs})}
    remaining, pending = n_iter, []
    if checkpoint is not None and resume and os.path.exists(checkpoint):
        model, rng, pending = _resume(checkpoint, run)
        remaining = n_iter - model.n_iter
        if on_resume is not None:
            on_resume(model.n_iter)
        log.info("resuming the arm forward model from checkpoint %s at iteration %d of %d",
                 checkpoint, model.n_iter, n_iter)
    else:
        log.info("training the arm forward model: %d iterations, seed %d, train border %g, plant %s",
                 n_iter, seed, train_border, plant_mode)
    _train(model, remaining, rng, train_border, plant_mode, progress, callback, callback_every, chunk,
           checkpoint=checkpoint, checkpoint_every=checkpoint_every, run=run, pending=pending)
    if n_iter:
        log.info("trained: %d macro-classifiers, %d micro", model.n_macro, model.n_micro)
    return model


def _resume(path, run):
    from xcsf.checkpoint import check_same_run, load_checkpoint, restore_rng

    saved = load_checkpoint(path, XCSF)
    check_same_run(path, saved.state, run)
    est = saved.model
    position = saved.state.get("position")
    if position != est.n_iter_ or not 0 <= est.n_iter_ <= run["config"]["n_iter"]:
        raise ModelFileError(f"checkpoint {path} has an inconsistent position {position!r}")
    try:
        model = ArmForwardModel(est, saved.state["joint_scale_deg"], saved.state["info"])
    except (KeyError, TypeError, ValueError) as e:
        raise ModelFileError(f"checkpoint {path} has invalid arm metadata: {e}") from None
    pending = saved.arrays.get("pending_errors")
    pending = [pending] if pending is not None and pending.size else []
    return model, restore_rng(saved.state.get("sample_rng")), pending


def prediction_error(model: ArmForwardModel, n_test: int, rng: np.random.Generator,
                     train_border: float = 0.1, plant_mode: str = "kinematic") -> float:
    """Mean absolute error (averaged over dx, dy) of the model's predicted hand change on ``n_test``
    fresh samples drawn like the training samples (inside ``train_border``)."""
    n_test = int(n_test)
    if n_test < 1:
        raise ValueError(f"n_test must be >= 1, got {n_test}")
    ctx, change, hand = arm.sample_training_data(n_test, _check_border("train_border", train_border), rng,
                                                 plant=_plant(plant_mode))
    pred = model.xcsf.predict(change / model.joint_scale_deg, context=ctx)
    return float(np.mean(np.abs(pred - hand)))


def jacobian_field(model: ArmForwardModel, n: int = 7, wrist_deg: float | None = None, border: float = 0.1):
    """The learned and the true local Jacobians over an n x n grid of shoulder x elbow postures inside
    the ranges shrunk by ``border``, the wrist at ``wrist_deg`` (default: the centre of its range), for
    ``tasks.plots.arm.plot_jacobian_field``: (hands (n*n, 2), learned (n*n, 2, 3), true (n*n, 2, 3),
    wrist_deg). Learned: the match set's fitness-weighted mean (what XCSF's system prediction uses),
    NaN where no classifier matches; true: the analytic Jacobian. Both per radian."""
    lo, hi = arm.shrink_ranges(_check_border("border", border)).T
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
