"""Where one learning iteration's time goes as N grows: matching, the match set's update, the GA.

Run with the project venv, on a machine as quiet as you can find::

    .venv/bin/python benchmarks/scaling_breakdown.py [--n-values 1600 6400 25600] [--window 20000]
        [--seed 0] [--out docs/benchmarks/scaling_breakdown.json]

Classic XCSF on y = sin(2 pi (x1 + x2)), the estimator's defaults (as ``scaling.py``). Each N is
trained on fresh samples until its population is full plus as many iterations again (the steady
state), then copies of that population are timed over ``--window`` fresh samples (CPU time), all N
in the same rounds of 1,000 iterations (the machine's speed may change during a run; so it changes
every row alike, and the ratios between rows hold):

- ``full``: ``partial_fit`` in chunks of 1,000, as in ``scaling.py``;
- ``no GA``: the same with ``theta_ga`` infinite (matching, covering, the update; nothing is born
  or deleted); ``GA = full - no GA``;
- ``matching``: ``learning.match`` alone for each input, in one compiled loop;
- ``update = no GA - matching`` (the RLS and parameter updates of the match set and the rest of
  the loop);
- ``GA events``: iterations whose match set ran the GA, counted over 2,000 single steps of another
  copy (a GA stamps the set and both offspring with the iteration);
- ``deletion``: ``population.delete_excess`` removing two micro-classifiers (a GA event's two), in
  a compiled loop, after an untimed call (caches warm);
- ``identical-condition scan``: ``find_same_condition`` over all rows (a child that equals no
  row), the merge check of each offspring.

``GA per event = GA / events``; of it, ``2 x scan + deletion`` is the part that grows with N
whatever the match set. Each row's ``time ratio`` is its full time over the previous N's: a cost
that grows no faster than the match set would have ``time ratio <= [M] ratio``.

Prints the table and writes the rows as JSON (``--out``).
"""
from __future__ import annotations

import os

for _k in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMBA_NUM_THREADS"):
    os.environ[_k] = "1"

import argparse
import copy
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
if ROOT not in sys.path:
    sys.path.insert(0, ROOT)
if HERE not in sys.path:
    sys.path.insert(0, HERE)

import numba
import numpy as np
from _common import loadavg, machine_meta, render_table, shown, write_json
from scaling import make_data, warm_up

from xcsf import XCSF, learning
from xcsf import population as P
from xcsf._jit import size, static

DEFAULT_OUT = os.path.join(ROOT, "docs", "benchmarks", "scaling_breakdown.json")
CHUNK = 1000
REPS = 400


@numba.njit
def _matching(pop, prm, xs, mset, d2buf, kdim):
    k = size(kdim)
    total = 0
    for s in range(xs.shape[0]):
        total += learning.match(pop, prm, xs[s], k, mset, d2buf)
    return total


@numba.njit
def _deletions(pop, prm, rng, votes, reps):
    for _ in range(reps):
        pop.meta[P.N_MICRO] += 2
        pop.numerosity[0] += 2
        P.delete_excess(pop, prm, rng, votes)


@numba.njit
def _scans(pop, new, reps):
    found = 0
    for _ in range(reps):
        found += P.find_same_condition(pop.center, pop.stretch, pop.angle, new)
    return found


def _stream(model, rng, n):
    x, y = make_data(2, n, int(rng.integers(1 << 31)))
    for s in range(0, n, CHUNK):
        model.partial_fit(x[s:s + CHUNK], y[s:s + CHUNK])


def _ga_events(model, rng, steps=2000):
    x, y = make_data(2, steps, int(rng.integers(1 << 31)))
    events = 0
    for s in range(steps):
        t = model.n_iter_
        model.partial_fit(x[s:s + 1], y[s:s + 1])
        n = model.population_.meta[P.N_MACRO]
        events += bool(np.any(model.population_.timestamp[:n] == t))
    return events / steps


def steady_model(n_max: int, seed: int) -> XCSF:
    """A model trained on fresh samples until its population is full, then as long again."""
    rng = np.random.default_rng(seed)
    model = XCSF(n_max=n_max, eps0=0.01, random_state=seed)
    while not hasattr(model, "population_") or model.n_micro_ < n_max:
        if getattr(model, "n_iter_", 0) >= 100 * n_max:
            raise SystemExit(f"N = {n_max}: the population is not full after "
                             f"{model.n_iter_:,} iterations; no steady state to time")
        _stream(model, rng, CHUNK)
    full_at = model.n_iter_
    _stream(model, rng, full_at)
    model.full_at_ = full_at
    return model


class _Timings:
    """The copies and work arrays of one N, and its CPU seconds per measurement."""

    def __init__(self, base, seed, window):
        self.base = base
        self.full, self.no_ga = copy.deepcopy(base), copy.deepcopy(base)
        self.no_ga.params_ = self.no_ga.params_._replace(theta_ga=float("inf"))
        self.x, self.y = make_data(2, window, seed + 2)
        pop = base.population_
        k, cap = pop.center.shape[1], pop.center.shape[0]
        self.kdim = static(k)
        self.xs = np.random.default_rng(seed + 1).random((window, k))
        self.mset, self.d2buf = np.empty(cap, np.int64), np.empty(cap)
        self.votes = np.empty(P.votes_length(cap))
        self.deletion = copy.deepcopy(pop)
        self.n = int(pop.meta[P.N_MACRO])
        self.scan = copy.deepcopy(pop)
        P.copy_row(self.scan, 0, self.n)
        self.scan.center[self.n, 0] = -1.0       # equals no row: the scan runs to the end
        self.cpu = dict.fromkeys(("full", "no_ga", "matching", "deletion", "scan"), 0.0)
        self.matched = 0
        _matching(pop, base.params_, self.xs[:10], self.mset, self.d2buf, self.kdim)   # compile

    def _timed(self, key, fn, *args):
        c0 = time.process_time()
        out = fn(*args)
        self.cpu[key] += time.process_time() - c0
        return out

    def run_chunk(self, s):
        self._timed("full", self.full.partial_fit, self.x[s:s + CHUNK], self.y[s:s + CHUNK])
        self._timed("no_ga", self.no_ga.partial_fit, self.x[s:s + CHUNK], self.y[s:s + CHUNK])

    def run_matching(self, rows):
        pop, prm = self.base.population_, self.base.params_
        self.matched += self._timed("matching", _matching, pop, prm, self.xs[rows], self.mset,
                                    self.d2buf, self.kdim)

    def run_harnesses(self, reps, seed):
        """The deletion and the scan, each after one untimed call: with its rows in the caches, as
        after the match set's update (the other N's rounds in between would leave them cold)."""
        prm = self.base.params_
        _deletions(self.deletion, prm, np.random.default_rng(seed), self.votes, 1)
        _scans(self.scan, self.n, 1)
        self._timed("deletion", _deletions, self.deletion, prm, np.random.default_rng(seed),
                    self.votes, reps)
        self._timed("scan", _scans, self.scan, self.n, reps)


def breakdown(n_values, window: int, seed: int) -> list:
    """One row per N. Every N is timed in the same rounds, chunk by chunk, so that a change of the
    machine's speed during the run hits all N alike and the ratios between rows hold."""
    models = [steady_model(n, seed) for n in n_values]
    load = loadavg()[0]
    timings = [_Timings(m, seed, window) for m in models]
    rounds = window // CHUNK
    for r in range(rounds):
        for t in timings:
            t.run_chunk(r * CHUNK)
            t.run_matching(slice(r * CHUNK, (r + 1) * CHUNK))
            t.run_harnesses(max(1, REPS // rounds), seed + r)
    reps = rounds * max(1, REPS // rounds)
    rows = []
    for n_max, t in zip(n_values, timings):
        per_it = {k: v / window * 1e6 for k, v in t.cpu.items()}   # us per iteration
        events = _ga_events(copy.deepcopy(t.base), np.random.default_rng(seed + 3))
        ga = per_it["full"] - per_it["no_ga"]
        t_del = t.cpu["deletion"] / reps * 1e6
        t_scan = t.cpu["scan"] / reps * 1e6
        rows.append({
            "n_max": n_max, "population_full_at": int(t.base.full_at_), "macro_size": t.n,
            "mean_match_set": t.matched / window, "window": window,
            "us_full": per_it["full"], "us_no_ga": per_it["no_ga"], "us_matching": per_it["matching"],
            "us_update": per_it["no_ga"] - per_it["matching"], "us_ga": ga,
            "ga_events_per_iteration": events, "us_ga_per_event": ga / events if events else None,
            "us_deletion_two": t_del, "us_identical_condition_scan": t_scan,
            "us_growing_with_n_per_event": t_del + 2 * t_scan,
            "ns_per_row_deletion_two": t_del / t.n * 1e3, "loadavg_before": load,
        })
    return rows


def table(rows):
    head = ["N", "macro", "mean [M]", "full us", "matching", "update", "GA", "GA events/it",
            "GA us/event", "deletion (2)", "scan", "time ratio", "[M] ratio", "load"]
    lines = [head]
    prev = None
    for r in rows:
        ratio = "-" if prev is None else f"{r['us_full'] / prev['us_full']:.2f}x"
        mratio = "-" if prev is None else f"{r['mean_match_set'] / prev['mean_match_set']:.2f}x"
        ev = r["us_ga_per_event"]
        lines.append([f"{r['n_max']}", f"{r['macro_size']}", f"{r['mean_match_set']:.0f}",
                      f"{r['us_full']:.1f}", f"{r['us_matching']:.1f}", f"{r['us_update']:.1f}",
                      f"{r['us_ga']:.1f}", f"{r['ga_events_per_iteration']:.3f}",
                      "-" if ev is None else f"{ev:.1f}", f"{r['us_deletion_two']:.1f}",
                      f"{r['us_identical_condition_scan']:.1f}", ratio, mratio,
                      f"{r['loadavg_before']:.2f}"])
        prev = r
    return render_table(lines)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--n-values", type=int, nargs="+", default=[1600, 6400, 25600])
    ap.add_argument("--window", type=int, default=20_000)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", default=DEFAULT_OUT)
    args = ap.parse_args(argv)
    meta = machine_meta(sys.argv)
    meta["warmup_seconds"] = warm_up(args.seed)
    rows = breakdown(args.n_values, args.window, args.seed)
    print(table(rows))
    write_json(args.out, {"meta": meta, "rows": rows})
    print(f"wrote {shown(args.out)}")


if __name__ == "__main__":
    main()
