"""Training an arm's forward model (paper section 4, SPEC section 3), or its direct inverse model
(``inverse=True``, ``tasks.inverse_model``): one fresh sample from the plant per iteration
(``tasks.arm_model.sample_training_data``), learned by XCSF with separated inputs
(``tasks.forward_model``: what XCSF sees and how the model is kept).

- ``train_arm_model``: from scratch, seeded, with checkpoints that resume bit for bit;
- ``continue_training``: more iterations on a model;
- ``make_arm_model``: the untrained model (XCSF's parameters, the arm's record);
- ``prediction_error``: the mean absolute error on fresh samples drawn like the training ones.

Any arm of the testbed's convention (``arm``: an MJCF path; None: the paper's arm). The error
threshold ``eps0`` defaults to the paper's 1e-4 scaled to the arm (``ArmSpec.scaled``: hand changes
scale with the limbs): 1.8e-5 for the shipped 3-D arms in metres.
"""

from __future__ import annotations

import logging
import os
from pathlib import Path
from typing import Callable

import numpy as np

from tasks import paper_arm
from tasks.babbling import sample_training_data
from tasks.learned.base import JOINT_SCALE_DEG, ArmModel
from tasks.learned.forward import ArmForwardModel
from tasks.learned.inverse import INVERSE_EPS0, ArmInverseModel, hand_scale_of
from tasks.learned.record import CONTEXT_RANGES_KEY, PAPER_ARM, record_arm
from tasks.physics import ArmLike, arm_physics, load_physics, utility_physics
from tasks.plant import Plant
from tasks.plant_modes import DEFAULT_CONTROL_RATE_HZ, PLANT_MODES
from tasks.postures import denormalise_posture
from xcsf import XCSF, ModelFileError
from xcsf._files import jsonable

__all__ = [
    "DEFAULT_CHUNK",
    "PAPER_EPS0",
    "train_arm_model",
    "make_arm_model",
    "sample_rng",
    "continue_training",
    "prediction_error",
]

log = logging.getLogger(__name__)

#: ``callback(model, iteration, train_errors)`` of the training loops.
Callback = Callable[[ArmModel, int, np.ndarray], None]

#: Samples generated at once while training (memory stays a few hundred kB).
DEFAULT_CHUNK = 1000
#: The paper's error threshold for its arm (section 4).
PAPER_EPS0 = 1e-4


def _check_border(name, b):
    b = float(b)
    if not 0.0 <= b < 0.5:
        raise ValueError(f"{name} must be a fraction in [0, 0.5), got {b:g}")
    return b


def _plant(plant_mode, model: ArmModel | None = None):
    """The plant that training samples come from, for the model's arm (None: the paper's); a plant
    mode that cannot drive the arm is refused by name (``ArmPhysics.check_plant``)."""
    if plant_mode not in PLANT_MODES:
        raise ValueError(f"plant_mode must be one of {PLANT_MODES}, got {plant_mode!r}")
    spec = None if model is None or model.arm_record == PAPER_ARM else model.arm()
    if model is not None and model.arm_record != PAPER_ARM and spec is None:
        raise FileNotFoundError(f"the arm file {model.arm_record['file']} of this model is not there: "
                                "cannot draw training samples from its arm")
    if plant_mode == "kinematic":
        # the paper's arm: sample_training_data's cached kinematic plant (fast path)
        return None if spec is None else Plant("kinematic", physics=utility_physics(spec))
    physics = load_physics() if spec is None else load_physics(spec)
    physics.check_plant(plant_mode)
    if plant_mode == "continuous":  # babbling in time at the model's control rate (tasks.babbling)
        rate = (model.info if model is not None else {}).get("control_rate", DEFAULT_CONTROL_RATE_HZ)
        return Plant("continuous", physics=physics, control_rate=rate)
    return Plant("dynamic", physics=physics)


def _model_context(model: ArmModel, ctx: np.ndarray, plant) -> np.ndarray:
    """Samples' contexts (normalised over the plant's ranges) in the model's frame: the same array
    unless the model keeps another frame (a model carried over to a body with narrower ranges)."""
    if CONTEXT_RANGES_KEY not in model.arm_record:
        return ctx
    return model.context(denormalise_posture(ctx, plant.ranges_deg))


def _partial_fit(est: XCSF, x, y, ctx) -> np.ndarray:
    """``est.partial_fit(x, y, context=ctx)``, returning XCSF's online errors: per sample, the mean
    absolute error of the system prediction before learning from it (what Figure 4 plots)."""
    return est.partial_fit(x, y, context=ctx).train_errors_


def continue_training(model: ArmModel, n_iter: int, rng: np.random.Generator,
                      train_border: float = 0.1, plant_mode: str = "kinematic", progress: bool = False,
                      callback: Callback | None = None, callback_every: int = 1000,
                      chunk: int = DEFAULT_CHUNK) -> ArmModel:
    """``n_iter`` more iterations, one fresh sample each (drawn from ``rng``), on ``model``.

    ``callback(model, iteration, train_errors)`` runs after every ``callback_every`` iterations
    (counted on the model's global counter) and at the end, ``train_errors`` being the system
    prediction's errors on the samples of that stretch before learning from them.

    Samples are drawn in blocks that end at global multiples of ``chunk`` (and at callback
    boundaries): with the defaults, training 20k iterations at once, or in stretches of 10k, with or
    without a callback every 1000, sees the same samples and gives the same model.

    Parameters
    ----------
    model : ArmModel
        The forward or inverse model to train on (changed in place).
    n_iter : int
        More iterations, >= 0.
    rng : numpy.random.Generator
        The sample stream (``sample_rng`` for a run's).
    train_border : float, default 0.1
        Fraction of each joint range left out at both ends, in [0, 0.5).
    plant_mode : str, default 'kinematic'
        The plant the samples come from (``tasks.plant_modes.PLANT_MODES``).
    progress : bool, default False
        A progress bar.
    callback : Callback, optional
        ``callback(model, iteration, train_errors)``.
    callback_every : int, default 1000
        Iterations between callbacks, >= 1.
    chunk : int, default DEFAULT_CHUNK
        Samples drawn at once.

    Returns
    -------
    ArmModel
        ``model``, trained on.

    Raises
    ------
    ValueError
        ``n_iter``, ``callback_every``, ``train_border`` or ``plant_mode`` out of range, or a plant
        mode that cannot drive the arm (``DriveError``).
    FileNotFoundError
        The model's arm file is not there.
    """
    return _train(model, n_iter, rng, train_border, plant_mode, progress, callback, callback_every, chunk)


def _train(model: ArmModel, n_iter: int, rng: np.random.Generator, train_border: float,
           plant_mode: str, progress: bool, callback, callback_every: int, chunk: int,
           checkpoint=None, checkpoint_every: int = 10_000, run: dict | None = None,
           pending: list | None = None) -> ArmModel:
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
    plant = _plant(plant_mode, model)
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
            ctx, change, hand = sample_training_data(n, train_border, rng, plant=plant)
            errors = _partial_fit(est, *model.training_sample(_model_context(model, ctx, plant), change, hand))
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


def _write_checkpoint(path, model: ArmModel, rng, run, pending) -> None:
    from xcsf.checkpoint import rng_state, save_checkpoint

    state = {**run, "position": model.n_iter, "sample_rng": rng_state(rng),
             "joint_scale_deg": model.joint_scale_deg, "info": jsonable(model.info),
             "arm_record": jsonable(model.arm_record)}
    if isinstance(model, ArmInverseModel):
        state["hand_scale"] = model.hand_scale
    try:
        save_checkpoint(path, model.xcsf, state,
                        {"pending_errors": np.concatenate(pending) if pending else np.zeros(0)})
    except OSError as e:
        from xcsf._files import noted

        resume = ("the same call resumes from the checkpoint kept" if os.path.exists(path)
                  else "no checkpoint was kept to resume from")
        raise noted(e, f"training stopped at iteration {model.n_iter}: {resume}") from None
    log.info("checkpoint: iteration %d written to %s", model.n_iter, path)


def sample_rng(seed: int) -> np.random.Generator:
    """The generator of a run's training samples: ``default_rng([seed, 0])``.

    Parameters
    ----------
    seed : int
        The run's seed.

    Returns
    -------
    numpy.random.Generator
    """
    return np.random.default_rng([int(seed), 0])


def make_arm_model(seed: int, train_border: float = 0.1, n_max: int = 6400, eps0: float | None = None,
                   compaction_iteration: int | None = None, plant_mode: str = "kinematic",
                   arm: ArmLike = None, inverse: bool = False, inverse_context: str = "posture",
                   control_rate: float | None = None, **xcsf_kwargs) -> ArmModel:
    """An untrained forward model of ``arm`` (an MJCF path; None: the paper's arm): XCSF seeded with
    ``default_rng([seed, 1])``, ``eps0`` by default the arm's (``PAPER_EPS0`` scaled), ``info``
    filled in. ``inverse=True``: the direct inverse model (``tasks.inverse_model``) instead, eps0 by
    default ``INVERSE_EPS0`` (in its target units, joint change / 0.18 degrees, on every arm), its
    condition on ``inverse_context`` ('posture', or 'posture+direction': also the hand change's
    direction, ``tasks.inverse_model.CONTEXTS``). ``control_rate``: the continuous plant's babbling
    rate (Hz, default 50; its samples are hand changes per control period), kept in ``info``.

    Parameters
    ----------
    seed : int
        Seeds XCSF (``default_rng([seed, 1])``), >= 0.
    train_border : float, default 0.1
        Fraction of each joint range left out at both ends, in [0, 0.5) (kept in ``info``).
    n_max : int, default 6400
        XCSF's population size.
    eps0 : float, optional
        XCSF's error threshold; None: the arm's (``PAPER_EPS0`` scaled; inverse: ``INVERSE_EPS0``).
    compaction_iteration : int, optional
        Iteration at which compaction starts, >= 0; None: never.
    plant_mode : str, default 'kinematic'
        The plant the samples will come from (``tasks.plant_modes.PLANT_MODES``).
    arm : ArmLike, optional
        An MJCF path, an ``ArmSpec`` or an ``ArmPhysics``; None: the paper's arm.
    inverse : bool, default False
        The direct inverse model instead of the forward model.
    inverse_context : str, default 'posture'
        The inverse model's condition: 'posture' or 'posture+direction'.
    control_rate : float, optional
        The continuous plant's babbling rate (Hz); only with ``plant_mode='continuous'``.
    **xcsf_kwargs
        Other ``XCSF`` parameters.

    Returns
    -------
    ArmForwardModel or ArmInverseModel
        Untrained.

    Raises
    ------
    ValueError
        ``seed``, ``train_border``, ``plant_mode`` or ``compaction_iteration`` out of range,
        ``control_rate`` without the continuous plant, ``inverse_context`` for a forward model.
    TypeError
        An ``arm`` of another type, or a keyword ``XCSF`` does not take.
    FileNotFoundError
        No MJCF file at ``arm``.
    ArmFileError
        An MJCF file whose arm cannot be read (a ValueError).
    """
    seed = int(seed)
    if seed < 0:
        raise ValueError(f"seed must be >= 0, got {seed}")
    _check_border("train_border", train_border)
    physics = arm_physics(arm)
    if eps0 is None:
        eps0 = INVERSE_EPS0 if inverse else physics.spec.scaled(PAPER_EPS0)
    if plant_mode not in PLANT_MODES:
        raise ValueError(f"plant_mode must be one of {PLANT_MODES}, got {plant_mode!r}")
    if compaction_iteration is not None and int(compaction_iteration) < 0:
        raise ValueError(f"compaction_iteration must be None or >= 0, got {compaction_iteration}")
    est = XCSF(n_max=n_max, eps0=eps0, compaction_iteration=compaction_iteration,
               random_state=np.random.default_rng([seed, 1]), **xcsf_kwargs)
    info = {"seed": seed, "train_border": float(train_border), "plant_mode": plant_mode, "n_max": n_max,
            "eps0": eps0, "compaction_iteration": compaction_iteration, **xcsf_kwargs}
    if plant_mode == "continuous":
        info["control_rate"] = float(DEFAULT_CONTROL_RATE_HZ if control_rate is None else control_rate)
    elif control_rate is not None:
        raise ValueError(f"control_rate is the continuous plant's; plant_mode is {plant_mode!r}")
    record = PAPER_ARM if paper_arm.is_paper_arm(physics.spec) else record_arm(physics)
    if inverse:
        return ArmInverseModel(est, JOINT_SCALE_DEG, {**info, "inverse": True, "inverse_context": inverse_context},
                               record, hand_scale=hand_scale_of(physics.spec.reach), context=inverse_context)
    if inverse_context != "posture":
        raise ValueError(f"inverse_context={inverse_context!r} is for an inverse model (inverse=True)")
    return ArmForwardModel(est, JOINT_SCALE_DEG, info, record)


def train_arm_model(n_iter: int, seed: int, train_border: float = 0.1, n_max: int = 6400, eps0: float | None = None,
                    compaction_iteration: int | None = None, plant_mode: str = "kinematic",
                    arm: ArmLike = None,
                    progress: bool = False, callback: Callback | None = None, callback_every: int = 1000,
                    chunk: int = DEFAULT_CHUNK, checkpoint: str | os.PathLike | None = None,
                    checkpoint_every: int = 10_000, resume: bool = False,
                    on_resume: Callable[[int], None] | None = None, inverse: bool = False,
                    inverse_context: str = "posture", control_rate: float | None = None,
                    **xcsf_kwargs) -> ArmModel:
    """Trains a forward model from scratch for ``n_iter`` iterations (one fresh sample each).

    ``seed`` seeds both the sample stream (``sample_rng``: ``default_rng([seed, 0])``) and XCSF
    (``default_rng([seed, 1])``), so a seed fixes the run. ``arm``: an MJCF path (None: the paper's
    arm). Other keywords go to ``XCSF`` (its defaults are SPEC's; ``eps0`` by default the arm's:
    0.0001 for the paper's). ``callback(model, iteration, train_errors)``: see ``continue_training``.

    ``checkpoint``: a file that receives a checkpoint (``xcsf.checkpoint``: the XCSF model, the
    sample generator's state, the position and this call's configuration) at the first block end
    (a multiple of ``chunk``) at or after every multiple of ``checkpoint_every`` iterations, and at
    the end, each time atomically. ``resume=True`` with an existing checkpoint continues from it
    (after checking it was written by a call with the same arguments: ``CheckpointMismatch``
    otherwise); the final model is bit for bit the one of an uninterrupted run. Callbacks of the
    stretches finished before the checkpoint are not called again; ``on_resume(iteration)`` is
    called once the checkpoint has been read and checked.

    Parameters
    ----------
    n_iter : int
        Training iterations, >= 0.
    seed : int
        Seeds the sample stream and XCSF, >= 0.
    train_border : float, default 0.1
        Fraction of each joint range left out at both ends, in [0, 0.5).
    n_max : int, default 6400
        XCSF's population size.
    eps0 : float, optional
        XCSF's error threshold; None: the arm's.
    compaction_iteration : int, optional
        Iteration at which compaction starts; None: never.
    plant_mode : str, default 'kinematic'
        The plant the samples come from (``tasks.plant_modes.PLANT_MODES``).
    arm : ArmLike, optional
        An MJCF path, an ``ArmSpec`` or an ``ArmPhysics``; None: the paper's arm.
    progress : bool, default False
        A progress bar.
    callback : Callback, optional
        ``callback(model, iteration, train_errors)`` (``continue_training``).
    callback_every : int, default 1000
        Iterations between callbacks, >= 1.
    chunk : int, default DEFAULT_CHUNK
        Samples drawn at once; checkpoints fall on its multiples.
    checkpoint : str or os.PathLike, optional
        The checkpoint file.
    checkpoint_every : int, default 10000
        Iterations between checkpoints, an integer >= 1.
    resume : bool, default False
        Continue from an existing ``checkpoint``.
    on_resume : callable, optional
        ``on_resume(iteration)`` once a checkpoint has been read and checked.
    inverse : bool, default False
        Train the direct inverse model instead.
    inverse_context : str, default 'posture'
        The inverse model's condition (``make_arm_model``).
    control_rate : float, optional
        The continuous plant's babbling rate (Hz; default 50).
    **xcsf_kwargs
        Other ``XCSF`` parameters.

    Returns
    -------
    ArmForwardModel or ArmInverseModel
        The trained model.

    Raises
    ------
    ValueError
        An argument out of range (as ``make_arm_model`` and ``continue_training`` refuse them),
        ``resume=True`` without ``checkpoint``, ``checkpoint_every`` not an integer >= 1.
    TypeError
        An ``arm`` of another type, or a keyword ``XCSF`` does not take.
    FileNotFoundError
        The checkpoint's folder, or the arm's MJCF file, does not exist.
    ArmFileError
        An MJCF file whose arm cannot be read (a ValueError).
    CheckpointMismatch
        With ``resume``: a checkpoint written by a call with other arguments (a ValueError).
    ModelFileError
        With ``resume``: a checkpoint that cannot be read or is inconsistent (a ValueError).
    OSError
        A checkpoint could not be written (``WriteError``, saying what is kept to resume from).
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
    model = make_arm_model(seed, train_border, n_max, eps0, compaction_iteration, plant_mode, arm, inverse,
                           inverse_context, control_rate, **xcsf_kwargs)
    rng = sample_rng(seed)
    config = {"n_iter": n_iter, "seed": seed, "train_border": train_border, "n_max": n_max,
              "eps0": model.info["eps0"], "compaction_iteration": compaction_iteration,
              "plant_mode": plant_mode, "chunk": max(1, int(chunk)),
              "callback_every": int(callback_every) if callback is not None else None,
              "xcsf_kwargs": xcsf_kwargs}
    if model.arm_record != PAPER_ARM:  # (so that checkpoints of the paper's arm keep their config)
        config["arm"] = model.arm_record
    if plant_mode == "continuous":
        config["control_rate"] = model.info["control_rate"]
    if inverse:  # (so that forward models' checkpoints keep theirs)
        config["inverse"] = True
        config["inverse_context"] = inverse_context
    run = {"kind": CHECKPOINT_KIND, "config": jsonable(config)}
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
        args = (est, saved.state["joint_scale_deg"], saved.state["info"], saved.state.get("arm_record"))
        inverse = run["config"].get("inverse", False)
        model = (ArmInverseModel(*args, hand_scale=saved.state["hand_scale"], context=run["config"]["inverse_context"])
                 if inverse else ArmForwardModel(*args))
    except (KeyError, TypeError, ValueError) as e:
        raise ModelFileError(f"checkpoint {path} has invalid arm metadata: {e}") from None
    pending = saved.arrays.get("pending_errors", np.zeros(0))
    every, n_iter = run["config"].get("callback_every"), run["config"]["n_iter"]
    due = 0 if every is None or position == n_iter else position % every  # errors since the last callback
    if not (pending.ndim == 1 and pending.dtype.kind == "f" and pending.size == due and np.all(np.isfinite(pending))
            and np.all(pending >= 0)):
        raise ModelFileError(f"checkpoint {path} has inconsistent extra_pending_errors ({pending.size} values at "
                             f"position {position}, {due} finite non-negative ones expected)")
    pending = [pending.astype(float)] if pending.size else []
    return model, restore_rng(saved.state.get("sample_rng")), pending


def prediction_error(model: ArmModel, n_test: int, rng: np.random.Generator,
                     train_border: float = 0.1, plant_mode: str = "kinematic") -> float:
    """Mean absolute error (averaged over the outputs) of the model's prediction on ``n_test`` fresh
    samples of its arm drawn like the training samples (inside ``train_border``): of the hand change
    for a forward model, of the joint change / 0.18 degrees for an inverse model.

    Parameters
    ----------
    model : ArmModel
        A fitted forward or inverse model.
    n_test : int
        Fresh samples, >= 1.
    rng : numpy.random.Generator
        Draws the samples.
    train_border : float, default 0.1
        Fraction of each joint range left out at both ends, in [0, 0.5).
    plant_mode : str, default 'kinematic'
        The plant the samples come from (``tasks.plant_modes.PLANT_MODES``).

    Returns
    -------
    float
        The mean absolute error.

    Raises
    ------
    ValueError
        ``n_test``, ``train_border`` or ``plant_mode`` out of range, or a plant mode that cannot
        drive the arm (``DriveError``).
    FileNotFoundError
        The model's arm file is not there.
    """
    n_test = int(n_test)
    if n_test < 1:
        raise ValueError(f"n_test must be >= 1, got {n_test}")
    plant = _plant(plant_mode, model)
    ctx, change, hand = sample_training_data(n_test, _check_border("train_border", train_border), rng,
                                                       plant=plant)
    x, y, context = model.training_sample(_model_context(model, ctx, plant), change, hand)
    return float(np.mean(np.abs(model.xcsf.predict(x, context=context) - y)))

