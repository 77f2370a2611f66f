"""What a population must satisfy before the compiled kernels may see it.

A model file's digest proves the file whole, not sane: anyone can recompute it. So every
population read from a file (``XCSF.load``, checkpoints) and every population about to be written
(``XCSF.save``, every checkpoint) goes through ``check_population``, which verifies each invariant the kernels rely
on and refuses the first violation with a ``ModelFileError`` naming the place and the array
(``pop_<field>[row]``, the file's own member names). The kernels check none of this, and a
violation can crash them (a numerosity sum that wraps around: SIGSEGV), poison what they learn
(a negative experience: NaN errors) or change results silently (a zeroed transform).

The invariants, for the live rows ``i < n_macro`` (rows beyond are free slots that the kernels
write before they read them):

* shapes and dtypes as ``population.layout`` gives for the model's ``n_max`` and dimensions;
* counts: ``0 <= n_macro <= n_micro <= n_max + 1`` (one covering beyond ``n_max`` may stay to the
  next iteration when deletion removed the first), every numerosity in ``[1, n_max + 1]`` and
  their sum equal to ``n_micro``; the compacting flag 0 or 1, and 1 exactly when
  ``compaction_iteration`` is set and ``n_iter`` has passed it;
* finite values everywhere, and: ``|center|``, ``|weights| <= MAX_ABS_VALUE`` (as inputs are,
  so that a prediction stays finite); ``stretch > 0`` (and ``1 / stretch`` finite); angles in
  ``[0, 2 pi]``; error ``>= 0``; fitness in ``[0, 1]`` (a relative accuracy; 0 is reached when
  accuracies underflow, and the deletion then takes that classifier first); set size in
  ``[1, n_max + 1]``; experience and time stamps integers in ``[0, n_iter]``;
  gain matrices exactly symmetric (the update reads one triangle) with a positive diagonal;
* ``transform`` equal, within ``TRANSFORM_TOLERANCE``, to ``diag(1/s) R^T`` of the row's stretch
  and angles (it is a cache of them). A mismatch is refused rather than recomputed: the stored
  values are the ones the kernels produced and keep using, so a resumed run stays bit for bit the
  run that was interrupted, and a file whose cache lies was not written by this library.
"""
from __future__ import annotations

import math

import numpy as np

from ._validation import MAX_ABS_VALUE
from .conditions import ELLIPSOID, KINDS, n_angles
from .io import ModelFileError
from .population import COMPACTING, N_MACRO, N_MICRO, Population, layout

__all__ = ["check_population", "MAX_ITERATIONS", "TRANSFORM_TOLERANCE", "model_layout",
           "transforms"]

#: Largest iteration count a model may record: time stamps are float64, exact integers up to here.
MAX_ITERATIONS = 2 ** 53
#: How far (relative to ``1 / stretch`` of its row) a stored transform entry may lie from the one
#: recomputed here: rounding differences of other ``sin``/``cos`` implementations are below 1e-12.
TRANSFORM_TOLERANCE = 1e-9
#: Relative slack of the fitness and set-size bounds (a convex combination rounds by an ulp).
_SLACK = 1e-9


def model_layout(model) -> dict:
    """``population.layout`` for a fitted (or loaded) ``XCSF``'s ``n_max`` and dimensions."""
    k, m = model.n_context_, model.n_outputs_
    p = 1 + (model.n_features_in_ if model.separated_ else k)
    return layout(int(model.n_max), k, n_angles(k, KINDS[model.condition]), m, p)


def transforms(stretch: np.ndarray, angle: np.ndarray, kind: int) -> np.ndarray:
    """``diag(1/s) R^T`` for every row (``conditions.write_transform`` vectorised over rows):
    ``R`` is the product of the plane rotations in lexicographic order."""
    n, k = stretch.shape
    with np.errstate(divide="ignore", over="ignore", invalid="ignore"):
        inv = 1.0 / stretch
        if kind != ELLIPSOID:
            out = np.zeros((n, k, k))
            out[:, np.arange(k), np.arange(k)] = inv
            return out
        rot = np.broadcast_to(np.eye(k), (n, k, k)).copy()
        a = 0
        for i in range(k):
            for j in range(i + 1, k):
                cs, sn = np.cos(angle[:, a])[:, None], np.sin(angle[:, a])[:, None]
                ri, rj = rot[:, :, i].copy(), rot[:, :, j].copy()
                rot[:, :, i] = cs * ri + sn * rj
                rot[:, :, j] = -sn * ri + cs * rj
                a += 1
        return np.swapaxes(rot, 1, 2) * inv[:, :, None]


def check_population(where: str, pop: Population, model) -> None:
    """Refuses a population that breaks an invariant of the module docstring.

    Parameters
    ----------
    where : str
        How messages begin: the file read (``"m.npz"``) or the write refused
        (``"cannot save m.npz"``).
    pop : Population
        The arrays to check (not changed).
    model : XCSF
        The model they belong to: its ``n_max``, ``condition``, ``compaction_iteration``, fitted
        dimensions and ``n_iter_``.

    Raises
    ------
    ModelFileError
        Naming ``where``, the array (``pop_<field>``, with the row where one is at fault) and the
        rule it breaks.
    """
    def refuse(field, what, row=None):
        at = "" if row is None else f"[{int(row)}]"
        raise ModelFileError(f"{where}: pop_{field}{at} {what}")

    expected = model_layout(model)
    for field, (dtype, shape) in expected.items():
        arr = getattr(pop, field)
        if arr.shape != shape or arr.dtype != dtype:
            refuse(field, f"is {arr.dtype} {arr.shape}, expected {dtype} {shape} (n_max="
                          f"{model.n_max} and the fitted dimensions)")
    n_max, n_iter = int(model.n_max), int(model.n_iter_)
    if not 0 <= n_iter <= MAX_ITERATIONS:
        raise ModelFileError(f"{where}: n_iter {n_iter} is outside [0, 2**53]")
    n_macro, n_micro, compacting = (int(v) for v in pop.meta)
    if not 0 <= n_macro <= n_max + 1:
        refuse("meta", f"holds {n_macro} macro-classifiers: must be in [0, n_max + 1 = {n_max + 1}]",
               N_MACRO)
    num = pop.numerosity[:n_macro]
    _first_bad("numerosity", (num >= 1) & (num <= n_max + 1), num,
               f"must be in [1, n_max + 1 = {n_max + 1}]", refuse)
    total = int(num.sum())   # no overflow: each is at most n_max + 1
    if n_micro != total or n_micro > n_max + 1:
        refuse("meta", f"records {n_micro} micro-classifiers, but the numerosities sum to {total}"
                       f" (and at most n_max + 1 = {n_max + 1} may be)", N_MICRO)
    due = model.compaction_iteration is not None and n_iter > int(model.compaction_iteration)
    if compacting not in (0, 1) or bool(compacting) != due:
        refuse("meta", f"holds the compacting flag {compacting}: must be {int(due)} after {n_iter} "
                       f"iterations with compaction_iteration={model.compaction_iteration!r}",
               COMPACTING)
    live = {f: getattr(pop, f)[:n_macro] for f in Population._fields if f != "meta"}
    for field in ("center", "stretch", "angle", "transform", "weights", "gain", "error", "fitness",
                  "set_size", "timestamp"):
        _first_bad(field, np.isfinite(live[field]), live[field], "is not finite", refuse)
    _first_bad("center", np.abs(live["center"]) <= MAX_ABS_VALUE, live["center"],
               f"is beyond |value| <= {MAX_ABS_VALUE:g}", refuse)
    _first_bad("weights", np.abs(live["weights"]) <= MAX_ABS_VALUE, live["weights"],
               f"is beyond |value| <= {MAX_ABS_VALUE:g}", refuse)
    with np.errstate(divide="ignore", over="ignore"):
        _first_bad("stretch", (live["stretch"] > 0) & np.isfinite(1.0 / live["stretch"]),
                   live["stretch"], "must be > 0 (a radius, its inverse finite)", refuse)
    _first_bad("angle", (live["angle"] >= 0) & (live["angle"] <= 2 * math.pi), live["angle"],
               "must be in [0, 2 pi]", refuse)
    _first_bad("error", live["error"] >= 0, live["error"], "must be >= 0 (a mean absolute error)",
               refuse)
    _first_bad("fitness", (live["fitness"] >= 0) & (live["fitness"] <= 1 + _SLACK), live["fitness"],
               "must be in [0, 1] (a relative accuracy)", refuse)
    size_top = (n_max + 1) * (1 + _SLACK)
    _first_bad("set_size", (live["set_size"] >= 1 - _SLACK) & (live["set_size"] <= size_top),
               live["set_size"], f"must be in [1, n_max + 1 = {n_max + 1}] (a match set's size)",
               refuse)
    exp = live["experience"]
    _first_bad("experience", (exp >= 0) & (exp <= n_iter), exp,
               f"must be in [0, n_iter = {n_iter}] (one update per iteration at most)", refuse)
    ts = live["timestamp"]
    _first_bad("timestamp", (ts >= 0) & (ts <= n_iter) & (ts == np.floor(ts)), ts,
               f"must be an iteration in [0, n_iter = {n_iter}]", refuse)
    gain = live["gain"]
    _first_bad("gain", gain == np.swapaxes(gain, 1, 2), gain,
               "is not symmetric (gain matrices are kept exactly symmetric)", refuse)
    diag = np.diagonal(gain, axis1=1, axis2=2)
    _first_bad("gain", diag > 0, diag, "has a diagonal entry <= 0", refuse)
    want = transforms(live["stretch"], live["angle"], KINDS[model.condition])
    with np.errstate(over="ignore", invalid="ignore"):
        close = np.abs(live["transform"] - want) <= TRANSFORM_TOLERANCE / live["stretch"][:, :, None]
    _first_bad("transform", close, live["transform"],
               "differs from diag(1/stretch) R(angle)^T, of which it is the cache", refuse)


def _first_bad(field, ok, values, what, refuse):
    """``refuse`` naming the first row (and element) where ``ok`` (shaped as ``values``) is False."""
    if ok.all():
        return
    index = np.unravel_index(int(np.argmin(ok.reshape(-1))), ok.shape)
    place = f" (element {tuple(int(i) for i in index[1:])})" if len(index) > 1 else ""
    refuse(field, f"is {values[index].item()!r}{place}: {what}", index[0])
