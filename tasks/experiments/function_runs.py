"""Experiment runner for the function experiments (Butz & Herbort 2008, section 3; Figures 1-3).

* :class:`RunSpec` describes one run: function, condition dimensions ``k`` (the paper's ``n``),
  outputs ``m``, modifiers ``a`` and ``b``, population size ``n_max``, ``iterations``,
  ``compaction_iteration``, evaluation interval and test-set size, ``seed`` and any further
  :class:`xcsf.XCSF` keyword (``params``).
* :func:`run_one` trains one XCSF online on fresh samples and records, every ``eval_every``
  iterations, the mean absolute error on a fixed test set and the population sizes.
* :func:`run_sweep` runs many specs in parallel (local process pool or a Dask cluster),
  saving each finished run as its own JSON file the moment it ends; rerunning resumes.
* :func:`aggregate` averages the curves over seeds, per configuration.

Choices the paper leaves open (written down here and in the README):

* Learning is online: every learning iteration sees a fresh uniform sample (drawn in chunks of
  ``chunk`` samples from a generator seeded by the run's seed); nothing is ever reused.
* The error curve is the mean absolute error (over outputs and samples) of the system prediction on
  a fixed test set of ``n_test`` fresh uniform samples drawn once per run from the seed (the same
  test set for every configuration that shares a seed, function shape and ``k``/``m``). The paper's
  XCSFJava plots the moving average of training errors instead; on fresh uniform samples both
  estimate the same generalisation error.
* The population sizes recorded are the macro-classifier count (distinct classifiers, what the
  paper's figures show) and the micro count (sum of numerosities, at most ``n_max``); also the share
  of test inputs that no condition contains (``XCSF.match_counts``), every ``UNMATCHED_EVERY``.
* :func:`run_branches` runs one spec with several compaction kinds, sharing the run up to the
  switch (the compaction comparison, ``compaction_compare``).
* Random streams: the test set comes from ``SeedSequence([seed, 0])``, the training samples from
  ``SeedSequence([seed, 1])`` and the XCSF model gets ``random_state=seed``. Same spec, same record,
  bit for bit, whichever backend runs it.
"""
from __future__ import annotations

import copy
import dataclasses
import hashlib
import json
import math
import os
import time
import warnings
from pathlib import Path
from typing import Iterable, Optional

import numpy as np

from . import sweep
from .functions import FUNCTIONS, get_function, sample

__all__ = ["RunSpec", "run_one", "run_branches", "fresh_state", "run_sweep", "aggregate", "load_records", "spec_path",
           "config_label", "BACKENDS"]

BACKENDS = sweep.BACKENDS
RECORD_FORMAT = 1
#: the share of test inputs that no condition contains is measured every this many iterations
#: (and at the end; None in between): it costs as much as the test error
UNMATCHED_EVERY = 10_000


# ---------------------------------------------------------------------------------------- specs
@dataclasses.dataclass(frozen=True)
class RunSpec:
    """One run. ``k`` is the number of condition dimensions (the paper's ``n``).

    ``params`` holds further :class:`xcsf.XCSF` keywords (``eps0``, ``beta``, ...), as a dict
    (stored sorted). ``snapshots`` lists iterations at which the whole population is kept in the
    record (besides the final one when ``keep_final_population``): Figures 1 and 3 need them.
    """
    function: str = "f1"
    k: int = 3
    m: int = 1
    a: float = 1.0
    b: float = 1.0
    n_max: int = 6400
    iterations: int = 500_000
    compaction_iteration: Optional[int] = 400_000
    eval_every: int = 1000
    n_test: int = 1000
    seed: int = 0
    eps0: float = 0.01
    params: tuple = ()
    snapshots: tuple = ()
    keep_final_population: bool = False
    chunk: int = 1000

    def __post_init__(self):
        # normalise so that equal specs have equal dicts, hashes and file names
        params = self.params
        if isinstance(params, dict):
            params = tuple(sorted(params.items()))
        object.__setattr__(self, "params", tuple((str(k), v) for k, v in params))
        object.__setattr__(self, "snapshots", tuple(sorted(int(s) for s in self.snapshots)))
        for name in ("a", "b", "eps0"):
            object.__setattr__(self, name, float(getattr(self, name)))
        self.validate()

    def validate(self):
        def integer(name, low):
            v = getattr(self, name)
            if not isinstance(v, (int, np.integer)) or isinstance(v, bool) or v < low:
                raise ValueError(f"{name}={v!r} is invalid: must be an integer >= {low}")

        if self.function not in FUNCTIONS:
            raise ValueError(f"function={self.function!r} is invalid: choose one of {sorted(FUNCTIONS)}")
        integer("k", 1)
        integer("m", 1)
        integer("n_max", 1)
        integer("iterations", 1)
        integer("eval_every", 1)
        integer("n_test", 1)
        integer("seed", 0)
        integer("chunk", 1)
        if self.function == "f3" and self.m > self.k:
            raise ValueError(f"f3 needs m <= k (output j uses condition dimension x_j), "
                             f"got m={self.m}, k={self.k}")
        ci = self.compaction_iteration
        if ci is not None and (not isinstance(ci, (int, np.integer)) or isinstance(ci, bool) or ci < 0):
            raise ValueError(f"compaction_iteration={ci!r} is invalid: must be None or an integer >= 0")
        for s in self.snapshots:
            if not 0 < s <= self.iterations:
                raise ValueError(f"snapshot iteration {s} is outside 1..{self.iterations}")
        for name in ("a", "b", "eps0"):
            if not math.isfinite(getattr(self, name)):
                raise ValueError(f"{name}={getattr(self, name)!r} is invalid: must be finite")
        reserved = {"n_max", "eps0", "compaction_iteration", "random_state"}
        clash = reserved.intersection(k for k, _ in self.params)
        if clash:
            raise ValueError(f"params may not set {sorted(clash)}: they are RunSpec fields")

    # ------------------------------------------------------------------ identity
    def to_dict(self) -> dict:
        d = dataclasses.asdict(self)
        d["params"] = {k: v for k, v in self.params}
        d["snapshots"] = list(self.snapshots)
        return d

    @classmethod
    def from_dict(cls, d: dict) -> "RunSpec":
        d = dict(d)
        d["params"] = tuple(sorted(d.get("params", {}).items()))
        d["snapshots"] = tuple(d.get("snapshots", ()))
        return cls(**d)

    def config(self) -> dict:
        """The spec without its seed: runs with equal configs are averaged by :func:`aggregate`."""
        d = self.to_dict()
        d.pop("seed")
        return d

    def digest(self) -> str:
        return hashlib.sha1(json.dumps(self.to_dict(), sort_keys=True).encode()).hexdigest()[:10]

    def name(self) -> str:
        """A readable, stable file stem: ``f2_k3_m1_a1_b1_N6400_it500000_c400000_s0_<hash>``."""
        c = "none" if self.compaction_iteration is None else self.compaction_iteration
        return (f"{self.function}_k{self.k}_m{self.m}_a{_num(self.a)}_b{_num(self.b)}_N{self.n_max}"
                f"_it{self.iterations}_c{c}_s{self.seed}_{self.digest()}")

    def xcsf_kwargs(self) -> dict:
        kw = {k: v for k, v in self.params}
        kw.update(n_max=self.n_max, eps0=self.eps0, compaction_iteration=self.compaction_iteration,
                  random_state=self.seed)
        return kw


def _num(v: float) -> str:
    """A short file-name-safe rendering of a number: 1.0 -> 1, 6.283185 -> 6.28319, -0.5 -> m0.5."""
    s = f"{v:.6g}"
    return s.replace("-", "m").replace("+", "")


def config_label(config: dict) -> str:
    """``f2 m=1 a=1 b=1`` (for legends and tables)."""
    return f"{config['function']} m={config['m']} a={_num(config['a'])} b={_num(config['b'])}"


# ---------------------------------------------------------------------------------------- one run
def _population(model) -> dict:
    """The population as JSON-able lists (what the ellipse plots need, plus a little more)."""
    c = model.classifiers()
    keep = ("center", "stretch", "rotation", "numerosity", "error", "experience", "fitness")
    return {key: c[key].tolist() for key in keep}


def run_one(spec: RunSpec) -> dict:
    """Train one XCSF on fresh samples of ``spec.function`` and return its learning curves.

    Returns a JSON-able dict: ``spec``, ``name``, ``curves`` (``iterations``, ``test_error``,
    ``macro``, ``micro``, one entry per ``eval_every`` iterations and at the end, and
    ``unmatched``, the share of test inputs no condition contains, every ``UNMATCHED_EVERY``
    iterations and at the end, None in between), ``final`` (``test_error``, ``macro``, ``micro``,
    ``summary``), ``compaction`` (macro/micro/error/unmatched at the last evaluation before
    compaction starts and at the end), ``populations`` (snapshots) and ``timing`` (seconds; the
    only entry that differs between identical runs).
    """
    return run_branches(spec)[0]


def run_branches(spec: RunSpec, compactions=None) -> list:
    """``[run_one(spec with params compaction=c) for c in compactions]`` (None: ``[run_one(spec)]``),
    bit for bit, sharing the iterations before the compaction switch, which do not depend on the
    kind of compaction: one run up to the switch, then a copy per kind. Needs the switch on an
    evaluation point (otherwise each kind runs from the start)."""
    if isinstance(spec, dict):
        spec = RunSpec.from_dict(spec)
    from xcsf.retune import set_learning_params  # imported here: remote workers import it on first use

    stops = set(range(spec.eval_every, spec.iterations + 1, spec.eval_every))
    stops |= {spec.iterations} | set(spec.snapshots)
    stops = sorted(stops)
    ci = spec.compaction_iteration
    specs = [spec] if compactions is None else [
        dataclasses.replace(spec, params={**dict(spec.params), "compaction": c}) for c in compactions]
    if len(specs) > 1 and (ci is None or ci not in stops or ci >= spec.iterations):
        return [run_branches(s)[0] for s in specs]
    f = get_function(spec.function)
    test, state = fresh_state(specs[0])
    t0 = time.perf_counter()
    shared = [s for s in stops if len(specs) > 1 and s <= ci]
    _advance(spec, f, test, state, shared)
    seconds = time.perf_counter() - t0
    records = []
    for branch_spec in specs:
        t1 = time.perf_counter()
        branch = copy.deepcopy(state) if len(specs) > 1 else state
        if len(specs) > 1:
            set_learning_params(branch["model"], compaction=dict(branch_spec.params)["compaction"])
        _advance(spec, f, test, branch, stops[len(shared):])
        records.append(_record(branch_spec, branch, seconds + time.perf_counter() - t1))
    return records


def fresh_state(spec: RunSpec):
    """The fixed test set of ``spec``'s run and its state before the first iteration (the model,
    the training sample stream, the curves): what ``_advance`` carries forward."""
    from xcsf import XCSF

    f = get_function(spec.function)
    test = sample(f, spec.n_test, spec.k, spec.m, spec.a, spec.b,
                  np.random.default_rng(np.random.SeedSequence([spec.seed, 0])))
    state = {"model": XCSF(**spec.xcsf_kwargs()), "done": 0, "populations": {},
             "train_rng": np.random.default_rng(np.random.SeedSequence([spec.seed, 1])),
             "curves": {"iterations": [], "test_error": [], "macro": [], "micro": [], "unmatched": []}}
    return test, state


def _advance(spec, f, test, state, stops):
    """Learn up to each of ``stops`` in turn, evaluating and keeping snapshots there."""
    model, curves, train_rng = state["model"], state["curves"], state["train_rng"]
    test_ctx, test_in, test_out = test
    for stop in stops:
        while state["done"] < stop:
            n = min(spec.chunk, stop - state["done"])
            ctx, inp, out = sample(f, n, spec.k, spec.m, spec.a, spec.b, train_rng)
            model.partial_fit(inp, out, context=ctx)
            state["done"] += n
        done = state["done"]
        if stop % spec.eval_every == 0 or stop == spec.iterations:
            pred = np.asarray(model.predict(test_in, context=test_ctx)).reshape(test_out.shape)
            curves["iterations"].append(done)
            curves["test_error"].append(float(np.abs(pred - test_out).mean()))
            curves["macro"].append(model.n_macro_)
            curves["micro"].append(model.n_micro_)
            due = done % UNMATCHED_EVERY == 0 or done == spec.iterations
            curves["unmatched"].append(float(np.mean(model.match_counts(test_ctx) == 0)) if due else None)
        if stop in spec.snapshots:
            state["populations"][str(stop)] = _population(model)


def _record(spec, state, seconds) -> dict:
    """The run record (see ``run_one``) of a finished run's ``state``."""
    model, curves, populations = state["model"], state["curves"], dict(state["populations"])
    if spec.keep_final_population:
        populations["final"] = _population(model)
    ci = spec.compaction_iteration
    compaction = None
    if ci is not None and ci < spec.iterations:
        before = [i for i, it in enumerate(curves["iterations"]) if it <= ci]
        b = before[-1] if before else None
        compaction = {
            "iteration": ci,
            "macro_before": None if b is None else curves["macro"][b],
            "micro_before": None if b is None else curves["micro"][b],
            "error_before": None if b is None else curves["test_error"][b],
            "macro_after": curves["macro"][-1], "micro_after": curves["micro"][-1],
            "error_after": curves["test_error"][-1],
            "unmatched_before": None if b is None else curves["unmatched"][b],
            "unmatched_after": curves["unmatched"][-1],
        }
    return {
        "format": RECORD_FORMAT,
        "name": spec.name(),
        "spec": spec.to_dict(),
        "curves": curves,
        "final": {"test_error": curves["test_error"][-1], "macro": curves["macro"][-1],
                  "micro": curves["micro"][-1], "summary": model.summary()},
        "compaction": compaction,
        "populations": populations,
        "timing": {"seconds": seconds, "iterations_per_second": spec.iterations / max(seconds, 1e-9)},
    }


# ---------------------------------------------------------------------------------------- files
def spec_path(spec: RunSpec, out_dir) -> Path:
    return Path(out_dir) / _spec_file(spec)


def _load_existing(spec: RunSpec, path: Path) -> Optional[dict]:
    """The saved record for ``spec``, or None if missing, unreadable or for another spec."""
    if not path.exists():
        return None
    try:
        with open(path) as fh:
            rec = json.load(fh)
    except (OSError, ValueError) as exc:
        warnings.warn(f"ignoring unreadable run file {path} ({exc}); it will be recomputed", stacklevel=2)
        return None
    if not isinstance(rec, dict) or rec.get("spec") != spec.to_dict() or "curves" not in rec:
        warnings.warn(f"run file {path} does not hold this spec; it will be recomputed", stacklevel=2)
        return None
    return rec


def load_records(out_dir) -> list:
    """Every run record (``*.json`` with a ``spec`` and ``curves``) in ``out_dir``."""
    records = []
    for path in sorted(Path(out_dir).glob("*.json")):
        try:
            with open(path) as fh:
                rec = json.load(fh)
        except (OSError, ValueError):
            continue
        if isinstance(rec, dict) and "spec" in rec and "curves" in rec:
            records.append(rec)
    return records


# ---------------------------------------------------------------------------------------- sweeps
def _spec_file(spec: RunSpec) -> str:
    return f"{spec.name()}.json"


def _postfix(rec: dict) -> dict:
    return {"err": f"{rec['final']['test_error']:.2e}", "macro": rec["final"]["macro"]}


def run_sweep(specs: Iterable[RunSpec], out_dir, backend: str = "process", address=None,
              jobs: Optional[int] = None, progress: bool = True, cluster_kwargs: Optional[dict] = None,
              desc: str = "runs") -> list:
    """Runs every spec (skipping those already saved in ``out_dir``); returns their records in order.

    The runner is ``tasks.experiments.sweep.run_sweep`` (backends 'process', 'serial', 'dask'); each
    finished run is ``out_dir/<spec name>.json``.
    """
    specs = [s if isinstance(s, RunSpec) else RunSpec.from_dict(s) for s in specs]
    records, _ = sweep.run_sweep(specs, run_one, out_dir, _spec_file, _load_existing, backend=backend, jobs=jobs,
                                 address=address, cluster_kwargs=cluster_kwargs, progress=progress, desc=desc,
                                 postfix=_postfix)
    return records


# ---------------------------------------------------------------------------------------- averaging
def aggregate(records_or_dir) -> dict:
    """Average the curves over seeds, one entry per configuration (spec without its seed).

    Accepts a folder of run files or a list of records. Returns ``{"configs": [...]}``, each with
    ``config``, ``label``, ``n_runs``, ``seeds``, ``iterations`` and, for ``test_error``, ``macro``
    and ``micro``, the per-iteration ``mean`` and ``std`` (population standard deviation, ddof=0),
    plus ``final`` and ``compaction`` means. Configurations keep the order they first appear in.
    """
    if isinstance(records_or_dir, (str, os.PathLike)):
        records = load_records(records_or_dir)
    else:
        records = list(records_or_dir)
    groups = {}
    for rec in records:
        config = dict(rec["spec"])
        config.pop("seed")
        key = json.dumps(config, sort_keys=True)
        groups.setdefault(key, (config, []))[1].append(rec)
    out = []
    for config, recs in groups.values():
        recs = sorted(recs, key=lambda r: r["spec"]["seed"])
        its = recs[0]["curves"]["iterations"]
        for r in recs:
            if r["curves"]["iterations"] != its:
                raise ValueError(f"runs of {config_label(config)} have different evaluation points")
        entry = {"config": config, "label": config_label(config), "n_runs": len(recs),
                 "seeds": [r["spec"]["seed"] for r in recs], "iterations": its}
        for key in ("test_error", "macro", "micro", "unmatched"):
            if all(key in r["curves"] for r in recs):   # older records lack "unmatched"
                entry[key] = sweep.curve_stats([r["curves"][key] for r in recs])
        entry["final"] = {key: float(np.mean([r["final"][key] for r in recs]))
                          for key in ("test_error", "macro", "micro")}
        comps = [r["compaction"] for r in recs if r.get("compaction")]
        if comps and all(c["macro_before"] is not None for c in comps):
            entry["compaction"] = {"iteration": comps[0]["iteration"]}
            for key in ("macro_before", "micro_before", "error_before", "macro_after",
                        "micro_after", "error_after", "unmatched_before", "unmatched_after"):
                if all(c.get(key) is not None for c in comps):
                    entry["compaction"][key] = float(np.mean([c[key] for c in comps]))
        else:
            entry["compaction"] = None
        out.append(entry)
    return {"configs": out}
