"""``XCSF``: the learning classifier system as a scikit-learn style regressor.

Two ways to use it:

* classic XCSF: ``fit(X, y)``. Conditions match ``X`` (normalised to [0, 1] by
  ``condition_range``) and each classifier predicts linearly from ``[x0, x - c]``.
* separated inputs (Butz & Herbort 2008): ``fit(X, y, context=C)``. Conditions match the context
  ``C`` (normalised); predictions are linear in the prediction input ``X``: ``W @ [x0, X]``. The
  scale of ``X`` matters to RLS, whose start gain ``rls_delta * I`` assumes inputs of order 1:
  scale ``X`` to about [-1, 1] (the arm task divides joint changes by their maximum).

Learning is online: one sample per iteration. ``fit`` starts from an empty population; with
``n_iter`` larger than the data it samples with replacement, otherwise it takes a random
permutation (its first ``n_iter`` rows). ``partial_fit`` continues, one pass over the rows in the
order given. Every random choice comes from ``random_state``, so a seed fixes a run bit for bit.
"""
from __future__ import annotations

import logging
import math
import os
from typing import Callable, Dict, Optional, Tuple, Union

import numpy as np
from numpy.typing import ArrayLike
from sklearn.base import BaseEstimator, RegressorMixin
from sklearn.metrics import r2_score

from . import learning
from ._concurrency import Held, ModelInUseError, acquire
from ._files import jsonable
from ._validation import (
    COMPACTION_KINDS,
    MAX_ABS_VALUE,
    ConditionRangeWarning,
    NonNumericInputError,
    check_condition_range,
    check_every,
    check_flag,
    check_n_iter,
    check_params,
    check_population_size,
)
from ._validation import as_2d as _as_2d
from .checkpoint import check_checkpoint_file, check_same_run, data_digest, load_checkpoint, rng_state, save_checkpoint
from .conditions import KINDS, n_angles, rotation_matrix
from .io import ModelFile, ModelFileError, read_model_file, write_model_file
from .persistence import RUN_OPTIONS, file_layout, file_state, from_file_state
from .population import COMPACTING, COMPACTIONS, N_MACRO, N_MICRO, Params, allocate, votes_length
from .retune import apply_params, remember_fitted_params

__all__ = ["XCSF", "MAX_ABS_VALUE", "COMPACTION_KINDS", "NonNumericInputError", "ModelInUseError",
           "ConditionRangeWarning"]

#: What ``random_state`` accepts: None, a non-negative int or a numpy Generator.
RandomState = Union[None, int, np.random.Generator]
#: What ``condition_range`` accepts: ``'data'`` or a (low, high) pair of scalars or arrays.
ConditionRange = Union[str, Tuple[ArrayLike, ArrayLike]]
PathLike = Union[str, os.PathLike]

log = logging.getLogger(__name__)
_KIND_FIELDS = ("compaction_mode", "greedy_compaction", "compaction_subsumption", "greedy_mutual")


def _gather(pop, rows) -> dict:
    """Copies of the classifiers ``rows``' linear models (``np.take``: 3x faster than indexing)."""
    return {"weights": np.take(pop.weights, rows, axis=0), "numerosity": np.take(pop.numerosity, rows),
            "fitness": np.take(pop.fitness, rows), "error": np.take(pop.error, rows)}


class XCSF(RegressorMixin, BaseEstimator):
    """XCSF with rotating hyperellipsoidal conditions, RLS predictions and separated inputs.

    Parameters keep the names and defaults of ``SPEC.md`` (XCSFJava 1.1; Butz, Lanzi & Wilson 2008).
    ``mu=None`` means one mutated allele per offspring on average (``1 / number of alleles``).
    ``condition`` is ``'ellipsoid'`` (rotating), ``'axis_ellipsoid'`` or ``'interval'``.
    ``compaction_iteration`` is the learning iteration at which compaction starts (None: never);
    ``compaction`` names how (``COMPACTION_KINDS``; README): by default ``'matching'`` (condensation
    on the match set; ``'closest'`` is SPEC read literally, the default before). ``condition_range`` maps the
    condition input onto [0, 1]: a ``(low, high)`` pair of scalars or per-dimension arrays, or
    ``'data'`` for the minimum and maximum of the data of the first ``fit``/``partial_fit``.

    Run options (what ``clone`` and ``GridSearchCV`` set like any other parameter; ``fit`` takes
    each as a keyword override for one call): ``n_iter``, the number of learning iterations of
    ``fit`` (None: one per sample), and ``progress``, whether ``fit`` shows a progress bar.

    As in scikit-learn, the constructor and ``set_params`` only store the values given; ``fit``
    and ``partial_fit`` check them all before they learn anything and raise ValueError naming the
    first one out of range.

    Parameters
    ----------
    n_max : int, default 6400
        Population size in micro-classifiers (N), an integer >= 1.
    beta : float, default 0.1
        Learning rate of the error, fitness and set-size estimates, in (0, 1].
    alpha : float, default 1.0
        Accuracy ``alpha * (eps0 / eps) ** nu`` above ``eps0``, in (0, 1].
    nu : float, default 5.0
        The accuracy's exponent, > 0.
    eps0 : float, default 0.01
        Error threshold: a classifier of error at most ``eps0`` is accurate, > 0.
    theta_ga : float, default 50
        GA threshold on the match set's mean time stamp, >= 0.
    tau : float, default 0.4
        Tournament size as a fraction of the match set, in (0, 1].
    chi : float, default 1.0
        Crossover probability, in [0, 1].
    mu : float or None, default None
        Mutation probability per allele, in [0, 1]; None: 1 / the number of alleles.
    theta_del : float, default 20
        Deletion experience threshold, >= 0.
    delta : float, default 0.1
        Deletion's fitness fraction, in [0, 1].
    theta_sub : float, default 20
        GA subsumption's experience threshold, >= 0.
    subsumption : bool, default True
        Whether GA subsumption is on.
    r0 : float, default 1.0
        Covering stretch ``0.01 + U(0, 1) * r0`` per dimension, > 0.
    rls_delta : float, default 1000.0
        RLS start gain ``rls_delta * I``, > 0.
    rls_lambda : float, default 1.0
        RLS forgetting factor, in (0, 1].
    x0 : float, default 1.0
        Constant offset input of the linear prediction (finite).
    init_fitness : float, default 0.01
        Fitness of a covering classifier, in (0, 1].
    fitness_reduction : float, default 0.1
        An offspring's share of its parent's fitness, in (0, 1].
    angle_step : float, default pi / 4
        Largest mutation of an angle (radians), >= 0.
    condition : str, default 'ellipsoid'
        ``'ellipsoid'`` (rotating), ``'axis_ellipsoid'`` or ``'interval'``.
    compaction_iteration : int or None, default None
        Learning iteration at which compaction starts; None: never.
    compaction : str, default 'matching'
        How compaction works, one of ``COMPACTION_KINDS``.
    n_closest : int, default 20
        Numerosity that closest-classifier matching gathers, an integer >= 1.
    condition_range : 'data' or (low, high), default (0.0, 1.0)
        Maps the condition input onto [0, 1]: scalars or per-dimension arrays, or ``'data'``.
    random_state : None, int or numpy.random.Generator, default None
        Drives every random choice; a seed fixes a run bit for bit.
    n_iter : int or None, default None
        Run option: the learning iterations of ``fit``; None: one per sample.
    progress : bool, default False
        Run option: whether ``fit`` shows a progress bar.
    """

    def __init__(self, n_max: int = 6400, beta: float = 0.1, alpha: float = 1.0, nu: float = 5.0,
                 eps0: float = 0.01, theta_ga: float = 50, tau: float = 0.4, chi: float = 1.0,
                 mu: Optional[float] = None, theta_del: float = 20, delta: float = 0.1,
                 theta_sub: float = 20, subsumption: bool = True, r0: float = 1.0,
                 rls_delta: float = 1000.0, rls_lambda: float = 1.0, x0: float = 1.0,
                 init_fitness: float = 0.01, fitness_reduction: float = 0.1,
                 angle_step: float = math.pi / 4, condition: str = "ellipsoid",
                 compaction_iteration: Optional[int] = None, compaction: str = "matching",
                 n_closest: int = 20, condition_range: ConditionRange = (0.0, 1.0),
                 random_state: RandomState = None, n_iter: Optional[int] = None,
                 progress: bool = False):
        self.n_max = n_max
        self.beta = beta
        self.alpha = alpha
        self.nu = nu
        self.eps0 = eps0
        self.theta_ga = theta_ga
        self.tau = tau
        self.chi = chi
        self.mu = mu
        self.theta_del = theta_del
        self.delta = delta
        self.theta_sub = theta_sub
        self.subsumption = subsumption
        self.r0 = r0
        self.rls_delta = rls_delta
        self.rls_lambda = rls_lambda
        self.x0 = x0
        self.init_fitness = init_fitness
        self.fitness_reduction = fitness_reduction
        self.angle_step = angle_step
        self.condition = condition
        self.compaction_iteration = compaction_iteration
        self.compaction = compaction
        self.n_closest = n_closest
        self.condition_range = condition_range
        self.random_state = random_state
        self.n_iter = n_iter
        self.progress = progress

    # ------------------------------------------------------------------ parameters
    def _validate_params(self) -> None:
        """Raises ValueError naming the first parameter out of range (``fit`` and ``partial_fit``
        call it before learning). Replaces scikit-learn's ``_parameter_constraints`` check: the
        messages say ``name=value is invalid: what is valid``."""
        check_params(self.get_params(deep=False))

    def set_params(self, **params) -> "XCSF":
        """scikit-learn's: stores the values; ``fit``/``partial_fit`` check them (ValueError). On a
        fitted model the learning knobs take effect at once, and a parameter fixed by the fit is
        refused by name by ``partial_fit`` and ``save`` until the next ``fit`` (:mod:`xcsf.retune`).

        Parameters
        ----------
        **params
            Constructor parameters by name, with their new values.

        Returns
        -------
        XCSF
            The model itself.

        Raises
        ------
        ValueError
            A name that is not a parameter (scikit-learn's check).
        """
        super().set_params(**params)
        if hasattr(self, "population_"):
            try:
                apply_params(self)
            except ValueError:
                pass   # stored as given; partial_fit and save name it
        return self

    def _learning_params(self) -> dict:
        """The constructor parameters that define what is learned (not ``RUN_OPTIONS``), as JSON
        values: what a model file's ``params`` and a checkpoint's run check hold. A Generator
        ``random_state`` is stored as None (its state is stored separately)."""
        params = {k: v for k, v in self.get_params(deep=False).items() if k not in RUN_OPTIONS}
        if isinstance(params["random_state"], np.random.Generator):
            params["random_state"] = None
        cr = params["condition_range"]
        if not isinstance(cr, str):
            params["condition_range"] = [np.asarray(v, float).tolist() for v in cr]
        return params

    def _params(self, k):
        kind = KINDS[self.condition]
        n_alleles = 2 * k + n_angles(k, kind)
        return Params(
            n_max=int(self.n_max), beta=float(self.beta), alpha=float(self.alpha), nu=float(self.nu),
            eps0=float(self.eps0), theta_ga=float(self.theta_ga), tau=float(self.tau),
            chi=float(self.chi), mu=float(1.0 / n_alleles if self.mu is None else self.mu),
            theta_del=float(self.theta_del), delta=float(self.delta), theta_sub=float(self.theta_sub),
            subsumption=bool(self.subsumption), r0=float(self.r0), rls_delta=float(self.rls_delta),
            rls_lambda=float(self.rls_lambda), x0=float(self.x0),
            init_fitness=float(self.init_fitness), fitness_reduction=float(self.fitness_reduction),
            angle_step=float(self.angle_step), kind=kind, classic=not self.separated_,
            compaction_at=-1 if self.compaction_iteration is None else int(self.compaction_iteration),
            n_closest=int(self.n_closest), **dict(zip(_KIND_FIELDS, COMPACTIONS[self.compaction])))

    # ------------------------------------------------------------------ inputs
    def _prepare(self, X, y, context, fitting):
        """Validated arrays (cond normalised, phi, targets) for learning or prediction."""
        if fitting and not hasattr(self, "population_"):
            X = _as_2d("X", X)
            context = None if context is None else _as_2d("context", context)
        else:
            self._check_fitted()
            X = _as_2d("X", X, self.n_features_in_)
            if self.separated_ and context is None:
                raise ValueError("context is missing: the model was fitted with a context "
                                 "(condition input); pass context=... here too")
            if not self.separated_ and context is not None:
                raise ValueError("context was given, but the model was fitted without one "
                                 "(classic XCSF: conditions match X)")
            context = None if context is None else _as_2d("context", context, self.n_context_)
        cond_raw = X if context is None else context
        if context is not None and context.shape[0] != X.shape[0]:
            raise ValueError(f"X has {X.shape[0]} rows but context has {context.shape[0]}")
        targets = None
        if y is not None or fitting:
            targets = _as_2d("y", y, allow_1d=True)
            if targets.shape[0] != X.shape[0]:
                raise ValueError(f"X has {X.shape[0]} rows but y has {targets.shape[0]}")
            if hasattr(self, "population_") and targets.shape[1] != self.n_outputs_:
                raise ValueError(f"y has {targets.shape[1]} outputs, but the model was fitted "
                                 f"with {self.n_outputs_}")
        if fitting and not hasattr(self, "population_"):
            self._initialise(X, cond_raw, targets, context is not None,
                             np.asarray(y).ndim == 1)
        cond = np.ascontiguousarray((cond_raw - self.condition_low_) / self.condition_scale_)
        phi = X if self.separated_ else np.zeros((X.shape[0], 0))
        return cond, np.ascontiguousarray(phi), targets

    def _initialise(self, X, cond_raw, targets, separated, single_output):
        k, m = cond_raw.shape[1], targets.shape[1]
        n_ang, p = n_angles(k, KINDS[self.condition]), 1 + (X.shape[1] if separated else k)
        check_population_size(int(self.n_max), k, n_ang, m, p,
                              f"a population of n_max={self.n_max} for {k} condition columns")
        self.separated_, self.n_features_in_, self.n_context_ = separated, X.shape[1], k
        self.n_outputs_, self.single_output_ = m, single_output
        if isinstance(self.condition_range, str):
            low, high = cond_raw.min(axis=0), cond_raw.max(axis=0)
            high = np.where(high > low, high, low + 1.0)
        else:
            low, high = (np.broadcast_to(np.asarray(v, float), (k,)).copy()
                         for v in self.condition_range)
        scale = high - low   # a constant column at |x| > 2**53 gets low + 1.0 == low: scale 1 then
        self.condition_low_, self.condition_scale_ = low, np.where(scale > 0, scale, 1.0)
        self.params_ = self._params(k)
        self.population_ = allocate(int(self.n_max), k, n_ang, m, p)
        self.n_iter_ = 0
        self.rng_ = np.random.default_rng(self.random_state)
        remember_fitted_params(self)
        self._work()

    def _work(self):
        cap = self.population_.center.shape[0]
        if getattr(self, "_work_f", None) is None or self._work_f.shape[0] != cap + votes_length(cap):
            self._work_i = np.zeros(2 * cap, np.int64)
            self._work_f = np.zeros(cap + votes_length(cap))   # distances, then the deletion's votes
        return self._work_i, self._work_f

    def _exclusive(self, what: str, wait: bool = True) -> Held:  # see xcsf._concurrency
        return Held(acquire(self, what, wait))

    def _check_range(self, cond: np.ndarray) -> None:
        check_condition_range(cond, self.condition_low_, self.condition_scale_,
                              "context" if self.separated_ else "X")

    def _check_fitted(self):
        if not hasattr(self, "population_"):
            from sklearn.exceptions import NotFittedError
            raise NotFittedError("this XCSF model is not fitted yet: call fit or partial_fit first")

    # ------------------------------------------------------------------ learning
    def _learn(self, cond, phi, targets, order):
        work_i, work_f = self._work()
        errors = np.empty(order.shape[0])
        try:
            self.n_iter_ = int(learning.learn(self.population_, self.params_, cond, phi, targets,
                                              order, self.n_iter_, self.rng_, work_i, work_f, errors))
        except ZeroDivisionError:   # the deletion's, if its votes are NaN (no valid population)
            raise FloatingPointError(
                "the deletion votes are not finite: fitness or set-size estimates out of range (the "
                "model is left partially updated)") from None
        return errors

    def fit(self, X: ArrayLike, y: ArrayLike, context: Optional[ArrayLike] = None,
            n_iter: Optional[int] = None, progress: Optional[bool] = None,
            callback: Optional[Callable] = None, callback_every: int = 1000,
            checkpoint: Union[str, os.PathLike, None] = None, checkpoint_every: int = 10_000,
            resume: bool = False) -> "XCSF":
        """Learn from scratch for ``n_iter`` iterations (the constructor's ``n_iter``; None: one
        per sample).

        Run options given here override the constructor's for this call only (the parameters stay
        as they are): ``n_iter``, and ``progress=True`` for a progress bar (None: the
        constructor's). ``callback(model, iteration, train_errors)`` runs every ``callback_every``
        iterations (and at the end) with the training errors of that stretch: this is how the
        experiment runner records learning curves.

        ``checkpoint``: a file that receives a checkpoint (:mod:`xcsf.checkpoint`: the model plus
        the position in the sample order) every ``checkpoint_every`` iterations and at the end,
        atomically. With ``resume=True`` and an existing checkpoint, ``fit`` continues from it
        instead of starting over (it first checks the checkpoint was written by a fit of the same
        data, parameters, seed and ``n_iter``, and raises ``CheckpointMismatch`` otherwise); the
        final model is then bit for bit the model of an uninterrupted fit. Callbacks of the
        stretches finished before the checkpoint are not called again. Without a checkpoint file
        ``resume=True`` starts from scratch.

        Every parameter and option is checked before anything is learned: ValueError naming it.
        Another thread's ``fit`` or ``partial_fit`` on the same model meanwhile raises
        ``ModelInUseError``.

        Parameters
        ----------
        X : array-like of shape (n, d)
            Prediction input (classic XCSF: also the condition input).
        y : array-like of shape (n,) or (n, m)
            Targets.
        context : array-like of shape (n, k), optional
            Condition input (separated inputs); None: classic XCSF.
        n_iter : int, optional
            Learning iterations for this call; None: the constructor's.
        progress : bool, optional
            A progress bar for this call; None: the constructor's.
        callback : callable, optional
            ``callback(model, iteration, train_errors)``, every ``callback_every`` iterations and at the end.
        callback_every : int, default 1000
            Iterations between callbacks, >= 1.
        checkpoint : str or PathLike, optional
            A file that receives a checkpoint every ``checkpoint_every`` iterations and at the end.
        checkpoint_every : int, default 10000
            Iterations between checkpoints, >= 1.
        resume : bool, default False
            Continue from an existing ``checkpoint`` instead of starting over.

        Returns
        -------
        XCSF
            The model itself, fitted.

        Raises
        ------
        ValueError
            A parameter or option out of range, inputs that are not finite numbers of matching
            shapes, ``resume=True`` without ``checkpoint``.
        CheckpointMismatch
            With ``resume``: a checkpoint written by another run (a ValueError).
        ModelFileError
            With ``resume``: a checkpoint that cannot be read or is inconsistent (a ValueError).
        FileNotFoundError
            The checkpoint's folder does not exist (IsADirectoryError: ``checkpoint`` is a folder).
        OSError
            A checkpoint could not be written (``WriteError``: the previous one is kept).
        ModelInUseError
            Another thread is fitting the same model.
        FloatingPointError
            The population's estimates went out of range (the model is left partially updated).

        Warns
        -----
        ConditionRangeWarning
            Condition inputs outside ``condition_range``.
        """
        with self._exclusive("fit", wait=False):
            return self._fit(X, y, context, n_iter, progress, callback, callback_every, checkpoint,
                             checkpoint_every, resume)

    def _fit(self, X, y, context, n_iter, progress, callback, callback_every, checkpoint, checkpoint_every, resume):
        for attr in ("population_", "params_", "n_iter_", "rng_", "train_errors_"):
            self.__dict__.pop(attr, None)
        self._validate_params()
        n_iter = self.n_iter if n_iter is None else n_iter
        progress = self.progress if progress is None else progress
        check_n_iter(n_iter)
        check_flag(progress, "progress")
        check_every(callback_every, "callback_every")
        if checkpoint is None and resume:
            raise ValueError("resume=True needs checkpoint=<file>")
        if checkpoint is not None:
            check_every(checkpoint_every, "checkpoint_every")
            check_checkpoint_file(checkpoint)
        cond, phi, targets = self._prepare(X, y, context, fitting=True)
        self._check_range(cond)
        n = cond.shape[0]
        n_iter = n if n_iter is None else int(n_iter)
        start_rng = rng_state(self.rng_) if checkpoint is not None else None
        if n_iter <= n:
            order = self.rng_.permutation(n)[:n_iter]
        else:
            order = self.rng_.integers(0, n, size=n_iter)
        step = callback_every if callback is not None else max(1000, min(n_iter // 100, 20000))
        position, pending = 0, []
        run = None
        if checkpoint is not None:
            run = {"kind": "XCSF.fit", "params": self._learning_params(), "n_iter": n_iter,
                   "n_samples": n, "data": data_digest(cond, phi, targets),
                   "order_rng": start_rng}
            if resume and os.path.exists(checkpoint):
                position, pending = self._resume(checkpoint, run, step)
        bar = None
        if progress:
            from tqdm.auto import tqdm
            bar = tqdm(total=n_iter, initial=position, unit="it", desc="XCSF", smoothing=0.1)
        t = position
        while t < n_iter:
            stop = min(n_iter, (t // step + 1) * step)
            if run is not None:
                stop = min(stop, (t // checkpoint_every + 1) * checkpoint_every)
            errors = self._learn(cond, phi, targets, order[t:stop])
            pending.append(errors)
            if bar is not None:
                bar.update(stop - t)
            t = stop
            if t % step == 0 or t == n_iter:
                errors = np.concatenate(pending) if len(pending) > 1 else pending[0]
                pending = []
                self.train_errors_ = errors
                if bar is not None:
                    bar.set_postfix(err=f"{errors.mean():.2e}", macro=self.n_macro_, refresh=False)
                if callback is not None:
                    callback(self, self.n_iter_, errors)
            if run is not None and (t % checkpoint_every == 0 or t == n_iter):
                self._write_checkpoint(checkpoint, run, t, step, pending)
        if bar is not None:
            bar.close()
        return self

    def _write_checkpoint(self, path, run, position, step, pending):
        arrays = {"pending_errors": np.concatenate(pending) if pending else np.zeros(0)}
        if hasattr(self, "train_errors_"):
            arrays["train_errors"] = self.train_errors_
        save_checkpoint(path, self, {**run, "position": int(position), "step": int(step)}, arrays)

    def _resume(self, path, run, step):
        """Takes over the state of the checkpoint at ``path``; returns (position, pending errors)."""
        saved = load_checkpoint(path, type(self))
        check_same_run(path, saved.state, run)
        position = saved.state.get("position")
        loaded = saved.model
        if (not isinstance(position, int) or not 0 <= position <= run["n_iter"]
                or loaded.n_iter_ != position):
            raise ModelFileError(f"checkpoint {path} has an inconsistent position {position!r}")
        if (loaded.population_.center.shape != self.population_.center.shape
                or loaded.population_.weights.shape != self.population_.weights.shape):
            raise ModelFileError(f"checkpoint {path} holds a population of another shape")
        errors = {name: saved.arrays.get(name, np.zeros(0)) for name in ("train_errors", "pending_errors")}
        due = 0 if position % step == 0 or position == run["n_iter"] else position % step
        for name, a in errors.items():
            if not (a.ndim == 1 and np.all(np.isfinite(a))) or (
                    name == "pending_errors" and saved.state.get("step") == step and a.size != due):
                raise ModelFileError(f"checkpoint {path} has inconsistent extra_{name} ({a.size} values "
                                     f"at position {position}, {due} expected)")
        self.population_ = loaded.population_
        self.rng_ = loaded.rng_
        self.n_iter_ = loaded.n_iter_
        if "train_errors" in saved.arrays:
            self.train_errors_ = errors["train_errors"].astype(float)
        pending = []
        if saved.state.get("step") == step and errors["pending_errors"].size:
            pending = [errors["pending_errors"].astype(float)]
        log.info("resuming fit from checkpoint %s at iteration %d of %d", path, position, run["n_iter"])
        return position, pending

    def partial_fit(self, X: ArrayLike, y: ArrayLike, context: Optional[ArrayLike] = None) -> "XCSF":
        """Learn from each row once, in the order given (continues an existing model).

        Afterwards ``train_errors_`` holds, per row, the mean absolute error of the system
        prediction before learning from that row (XCSF's online error, what learning curves plot).
        The parameters are checked first, as in ``fit``; the run options do not apply here. A
        fitted model learns on with the learning knobs as they are now (``set_params``); a
        parameter that the fit fixed (``n_max``, ``condition``, ...: :mod:`xcsf.retune`) and that
        was changed since is refused by name.

        Parameters
        ----------
        X : array-like of shape (n, d)
            Prediction input (classic XCSF: also the condition input).
        y : array-like of shape (n,) or (n, m)
            Targets.
        context : array-like of shape (n, k), optional
            Condition input; given exactly when the model was fitted with one.

        Returns
        -------
        XCSF
            The model itself.

        Raises
        ------
        ValueError
            A parameter out of range or changed since the fit though fixed by it, inputs that are
            not finite numbers of the fitted shapes, a context missing or extra.
        ModelInUseError
            Another thread is fitting the same model.
        FloatingPointError
            The population's estimates went out of range (the model is left partially updated).

        Warns
        -----
        ConditionRangeWarning
            Condition inputs outside ``condition_range``.
        """
        with self._exclusive("partial_fit", wait=False):
            self._validate_params()
            if hasattr(self, "population_"):
                apply_params(self)   # the knobs set since; a changed fixed parameter is refused
            cond, phi, targets = self._prepare(X, y, context, fitting=True)
            self._check_range(cond)
            self.train_errors_ = self._learn(cond, phi, targets, np.arange(cond.shape[0]))
        return self

    # ------------------------------------------------------------------ prediction
    def predict(self, X: ArrayLike, context: Optional[ArrayLike] = None) -> np.ndarray:
        """The system prediction for each row: the fitness-weighted mean of the match set's linear
        predictions (zeros for an empty population).

        Parameters
        ----------
        X : array-like of shape (n, d)
            Prediction input (classic XCSF: also the condition input).
        context : array-like of shape (n, k), optional
            Condition input; given exactly when the model was fitted with one.

        Returns
        -------
        numpy.ndarray of shape (n,) or (n, m)
            One row per input; 1-D where the model was fitted on 1-D targets.

        Raises
        ------
        NotFittedError
            The model is not fitted.
        ValueError
            Inputs that are not finite numbers of the fitted shapes, a context missing or extra.
        """
        cond, phi, _ = self._prepare(X, None, context, fitting=False)
        out = np.zeros((cond.shape[0], self.n_outputs_))
        with self._exclusive("predict"):
            if self.population_.meta[N_MACRO] > 0:
                work_i, work_f = self._work()
                learning.predict(self.population_, self.params_, cond, phi, out, work_i, work_f)
        return out[:, 0] if self.single_output_ else out

    def score(self, X: ArrayLike, y: ArrayLike, context: Optional[ArrayLike] = None,
              sample_weight: Optional[ArrayLike] = None) -> float:
        """Coefficient of determination R^2 (scikit-learn's regressor convention).

        Parameters
        ----------
        X : array-like of shape (n, d)
            Prediction input, as ``predict`` takes it.
        y : array-like of shape (n,) or (n, m)
            True targets.
        context : array-like of shape (n, k), optional
            Condition input, as ``predict`` takes it.
        sample_weight : array-like of shape (n,), optional
            Weights of the rows.

        Returns
        -------
        float
            R^2 of ``predict(X, context)`` against ``y``.

        Raises
        ------
        NotFittedError
            The model is not fitted.
        ValueError
            Inputs as ``predict`` refuses them, or ``y`` of another length.
        """
        return r2_score(y, self.predict(X, context=context), sample_weight=sample_weight)

    def match_set(self, context: ArrayLike) -> np.ndarray:
        """Rows of the classifiers that match one condition input (the closest set where none
        matches, and always while compacting in the closest kinds), as the learner would use them.

        Parameters
        ----------
        context : array-like of shape (k,) or (1, k)
            One condition input (classic XCSF: one row of ``X``).

        Returns
        -------
        numpy.ndarray of int64
            Row indices into the population (empty for an empty population).

        Raises
        ------
        NotFittedError
            The model is not fitted.
        ValueError
            Not one row of ``n_context_`` finite numbers.
        """
        self._check_fitted()
        if (type(context) is np.ndarray and context.dtype == np.float64 and context.shape == (self.n_context_,)
                and all(abs(v) <= MAX_ABS_VALUE for v in context.tolist())):
            x = context  # one finite sample, as a control loop passes it: skips _as_2d (a third of the call)
        else:
            if np.ndim(context) == 1:
                context = np.reshape(context, (1, -1))
            x = _as_2d("context", context, self.n_context_)
            if x.shape[0] != 1:
                raise ValueError(f"match_set takes one condition input, got {x.shape[0]}")
            x = x[0]
        cond = (x - self.condition_low_) / self.condition_scale_
        if self.population_.meta[N_MACRO] == 0:
            return np.zeros(0, np.int64)
        lock = acquire(self, "match_set", True)
        try:
            work_i, work_f = self._work()
            return learning.match_set(self.population_, self.params_, np.ascontiguousarray(cond),
                                      work_i, work_f)
        finally:
            lock.release()

    def local_models(self, context: ArrayLike) -> dict:
        """The match set's linear models for one condition input: ``weights`` (M, m, 1 + d) with
        column 0 the offset, ``numerosity`` (M,), ``fitness`` (M,), ``error`` (M,).

        Parameters
        ----------
        context : array-like of shape (k,) or (1, k)
            One condition input, as ``match_set`` takes it.

        Returns
        -------
        dict
            ``weights``, ``numerosity``, ``fitness`` and ``error`` of the match set (copies).

        Raises
        ------
        NotFittedError
            The model is not fitted.
        ValueError
            Not one row of ``n_context_`` finite numbers.
        """
        with self._exclusive("local_models"):
            rows = self.match_set(context)
            return _gather(self.population_, rows)

    def local_models_batch(self, contexts: ArrayLike) -> dict:
        """``local_models`` for each row of ``contexts`` (n, k) in one compiled call: the match sets
        concatenated (``weights`` (S, m, 1 + d), ``numerosity``, ``fitness``, ``error`` (S,)) and
        ``offsets`` (n + 1,), row r's classifiers being ``offsets[r]:offsets[r + 1]``. For control
        loops that run many episodes side by side."""
        cond = self._contexts(contexts)
        pop = self.population_
        if pop.meta[N_MACRO] == 0:
            rows, offsets = np.zeros(0, np.int64), np.zeros(cond.shape[0] + 1, np.int64)
            return {**_gather(pop, rows), "offsets": offsets}
        with self._exclusive("local_models_batch"):
            work_i, work_f = self._work()
            rows, offsets = learning.match_sets(pop, self.params_, cond, work_i, work_f)
            return {**_gather(pop, rows), "offsets": offsets}

    def match_counts(self, contexts: ArrayLike) -> np.ndarray:
        """Per row of ``contexts`` (n, k), how many classifiers' conditions contain it (no closest
        fallback): 0 marks an input that no classifier covers (how compaction is judged)."""
        cond = self._contexts(contexts)
        with self._exclusive("match_counts"):
            return learning.match_counts(self.population_, self.params_, cond, *self._work())

    def _contexts(self, contexts) -> np.ndarray:   # rows (n, k) checked, then normalised
        self._check_fitted()
        x = _as_2d("contexts", contexts, self.n_context_)
        return np.ascontiguousarray((x - self.condition_low_) / self.condition_scale_)

    # ------------------------------------------------------------------ inspection
    @property
    def n_macro_(self) -> int:
        self._check_fitted()
        return int(self.population_.meta[N_MACRO])

    @property
    def n_micro_(self) -> int:
        self._check_fitted()
        return int(self.population_.meta[N_MICRO])

    @property
    def compacting_(self) -> bool:
        self._check_fitted()
        return bool(self.population_.meta[COMPACTING])

    def classifiers(self) -> dict:
        """The population as arrays, one row per macro-classifier (copies).

        Centres and stretches are in normalised condition space ([0, 1] per dimension);
        ``rotation`` is each ellipsoid's R (columns are its axes).

        Returns
        -------
        dict
            ``center``, ``stretch``, ``angle``, ``rotation``, ``weights``, ``error``, ``fitness``,
            ``numerosity``, ``experience``, ``set_size`` and ``timestamp``, one row per classifier.

        Raises
        ------
        NotFittedError
            The model is not fitted.
        """
        self._check_fitted()
        pop, n = self.population_, self.n_macro_
        k = self.n_context_
        kind = self.params_.kind
        rot = np.array([rotation_matrix(pop.angle[i], k) if kind == 0 else np.eye(k)
                        for i in range(n)]).reshape(n, k, k)
        return {"center": pop.center[:n].copy(), "stretch": pop.stretch[:n].copy(),
                "angle": pop.angle[:n].copy(), "rotation": rot,
                "weights": pop.weights[:n].copy(), "error": pop.error[:n].copy(),
                "fitness": pop.fitness[:n].copy(), "numerosity": pop.numerosity[:n].copy(),
                "experience": pop.experience[:n].copy(), "set_size": pop.set_size[:n].copy(),
                "timestamp": pop.timestamp[:n].copy()}

    def summary(self) -> dict:
        """A few numbers that describe the population (what a log line or a table shows).

        Returns
        -------
        dict
            ``iterations``, ``macro``, ``micro``, ``compacting``, and the numerosity-weighted
            ``mean_error``, ``mean_experience``, ``mean_stretch`` and ``accurate_fraction`` (NaN
            for an empty population).

        Raises
        ------
        NotFittedError
            The model is not fitted.
        """
        self._check_fitted()
        pop, n = self.population_, self.n_macro_
        num = pop.numerosity[:n]
        w = num / max(num.sum(), 1)
        return {"iterations": self.n_iter_, "macro": n, "micro": self.n_micro_,
                "compacting": self.compacting_,
                "mean_error": float(w @ pop.error[:n]) if n else float("nan"),
                "mean_experience": float(w @ pop.experience[:n]) if n else float("nan"),
                "mean_stretch": float(w @ pop.stretch[:n].mean(axis=1)) if n else float("nan"),
                "accurate_fraction": float(w @ (pop.error[:n] < self.eps0)) if n else float("nan")}

    # ------------------------------------------------------------------ persistence
    def save(self, path: PathLike, metadata: Optional[dict] = None) -> None:
        """Write the model to ``path`` (atomically; :mod:`xcsf.io`), with ``metadata`` (JSON values
        an application keeps with its model; ``load(path, with_metadata=True)`` gives it back).

        Parameters
        ----------
        path : str or PathLike
            The file to write (replaced atomically if it exists).
        metadata : dict, optional
            JSON values kept with the model.

        Raises
        ------
        NotFittedError
            The model is not fitted.
        ValueError
            A parameter changed since the fit that the file cannot hold, or a path that is not a
            regular file (``ModelFileError``: a population that would not load).
        TypeError
            ``metadata`` is not a dict.
        OSError
            The file cannot be written: FileNotFoundError for a missing folder, IsADirectoryError
            for a folder, ``WriteError`` (the old file kept) for a failed write.
        """
        with self._exclusive("save"):
            header, arrays = self._to_file_state(f"cannot save {path}")
            write_model_file(path, header, arrays, metadata=None if metadata is None else jsonable(metadata))

    @classmethod
    def load(cls, path: PathLike, with_metadata: bool = False) -> Union["XCSF", Tuple["XCSF", Optional[dict]]]:
        """The model saved at ``path`` (a checkpoint reads as the model it holds); with
        ``with_metadata=True``, ``(model, metadata given to save or None)``. FileNotFoundError if
        there is none, IsADirectoryError for a folder; ``ModelFileError`` (a ValueError) naming the
        file and the problem if it is truncated, corrupt, foreign, of a newer version,
        inconsistent or does not match its digest.

        Parameters
        ----------
        path : str or PathLike
            A file written by ``save`` (or a checkpoint).
        with_metadata : bool, default False
            Also return the metadata given to ``save``.

        Returns
        -------
        XCSF or tuple of (XCSF, dict or None)
            The model; with ``with_metadata``, ``(model, metadata)``.

        Raises
        ------
        FileNotFoundError
            There is no file (IsADirectoryError: a folder).
        ModelFileError
            A ValueError naming the file and what is wrong with it.
        """
        file = read_model_file(path, cls._file_layout)
        model = cls._from_file_state(file)
        return (model, file.header.get("metadata")) if with_metadata else model

    def _to_file_state(self, where: str = "cannot save the model") -> Tuple[dict, Dict[str, np.ndarray]]:
        return file_state(self, where)   # see xcsf.persistence

    @classmethod
    def _from_file_state(cls, file: ModelFile) -> "XCSF":
        return from_file_state(cls, file)

    _file_layout = staticmethod(file_layout)

    def __getstate__(self):
        state = dict(super().__getstate__())
        for key in ("_lock", "_work_i", "_work_f"):
            state.pop(key, None)
        return state

    def __sklearn_tags__(self):
        tags = super().__sklearn_tags__()
        tags.target_tags.single_output = False
        tags.target_tags.multi_output = True
        return tags

