"""Distance to the arithmetic limit: flops of one learning iteration against this core's peak.

For each throughput row (problem, N) this trains our XCSF as ``throughput.py`` does (100k fresh
samples, seed 0), then, on the trained model:

* counts the floating-point operations of one learning iteration: matching all ``N_macro``
  classifiers (``2 k^2 + k`` each: ``x - c``, ``A (x - c)``, the squared norm), the update of the
  match set (per member the RLS step of ``rls.gain_step`` and ``weights_step``, the predictions
  before and after, the estimates), from the mean match-set size over 2,000 fresh samples;
  the GA (a few hundred flops per event, every ``theta_ga`` iterations at most) is left out;
* measures the CPU time per iteration (``partial_fit`` on 20,000 fresh samples) and of the
  matching alone (``learning.match_sets``: 2,000 samples in one compiled call);
* measures the core's peak: a numba loop of 32 independent multiply-add chains over 4 doubles
  (the kernels are compiled without fast-math, so LLVM does not fuse ``a * b + c``: the relevant
  peak is separate multiplies and adds; the FMA peak is printed too). The peak is measured again
  right before and right after each row's timings, and the row is set against their mean: this
  shared machine's speed has been seen to change by 1.7x between runs minutes apart.

Prints a table and writes ``docs/benchmarks/limits.json`` (``--out``)::

    .venv/bin/python benchmarks/limits.py [--iterations 100000] [--out docs/benchmarks/limits.json]
"""
from __future__ import annotations

import argparse
import os
import sys
import time

import numba
import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
sys.path[:0] = [HERE, ROOT]

import problems
from _common import write_json

from xcsf import XCSF, learning


def _chains(n, x, y):
    """128 independent chains of ``acc = acc * x + y``: enough to fill every pipeline."""
    acc = np.ones(128)
    for _ in range(n):
        for j in range(128):
            acc[j] = acc[j] * x + y
    return acc.sum()


_mul_add_chains = numba.njit(_chains)                 # as the kernels compile: no fusing
_fma_chains = numba.njit(fastmath=True)(_chains)      # a * b + c fused into one FMA


def peak(kernel, reps=50_000):
    kernel(10, 0.999, 1e-3)
    best = 1e9
    for _ in range(5):
        t = time.process_time()
        kernel(reps, 0.999, 1e-3)
        best = min(best, time.process_time() - t)
    return 2 * 128 * reps / best   # flops per second


def update_flops(p, m):
    """Flops of one match-set member's update (learning.update_members, rls.gain_step)."""
    upper = p * (p + 1) // 2
    gain = (2 * p * p + 2 * p) + p + 2 * p * p + 2 * p * p + 8 * upper
    weights = m * 4 * p                 # error and step
    predictions = 2 * m * 2 * p         # before (pv) and after the step
    estimates = m + 10                  # error sum, rates, error, set size, fitness share
    return gain + weights + predictions + estimates


def row(problem, n_max, iterations, seed=0):
    k, m = problems.dims(problem)
    p = k + 1
    x, y, xt, yt = problems.make_data(problem, iterations + 20_000, seed)
    model = XCSF(n_max=n_max, eps0=0.01, random_state=seed).fit(x[:iterations], y[:iterations],
                                                                n_iter=iterations)
    pop, prm = model.population_, model.params_
    work_i, work_f = model._work()
    cond = (xt[:2000] - model.condition_low_) / model.condition_scale_
    cond = np.ascontiguousarray(cond)
    learning.match_sets(pop, prm, cond[:10], work_i, work_f)
    before = peak(_mul_add_chains)
    t = time.process_time()
    rows, offsets = learning.match_sets(pop, prm, cond, work_i, work_f)   # one call: no Python
    match_s = (time.process_time() - t) / len(cond)
    n_macro = model.n_macro_
    n_match = len(rows) / len(cond)
    t = time.process_time()
    model.partial_fit(x[iterations:], y[iterations:])
    iter_s = (time.process_time() - t) / 20_000
    after = peak(_mul_add_chains)
    flops_match = n_macro * (2 * k * k + k)
    flops_update = n_match * update_flops(p, m)
    return {"problem": problem, "n_max": n_max, "k": k, "p": p, "m": m, "n_macro": n_macro,
            "mean_match_set": round(n_match, 1), "flops_match": flops_match,
            "flops_update": round(flops_update), "flops_iteration": round(flops_match + flops_update),
            "us_per_iteration": iter_s * 1e6, "us_matching": match_s * 1e6,
            "peak_before": before, "peak_after": after, "peak_flops_mul_add": 0.5 * (before + after)}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--iterations", type=int, default=100_000)
    ap.add_argument("--n-max", type=int, nargs="+", default=[6400, 1600])
    ap.add_argument("--problems", nargs="+", default=["sin2", "sin3", "lin5"])
    ap.add_argument("--out", default=os.path.join(ROOT, "docs", "benchmarks", "limits.json"))
    a = ap.parse_args(argv)
    peak_ma, peak_fma = peak(_mul_add_chains), peak(_fma_chains)
    rows = [row(pr, n, a.iterations) for pr in a.problems for n in a.n_max]
    print(f"peak (one core, at the start): {peak_ma / 1e9:.1f} Gflop/s with separate multiply and "
          f"add (the kernels' code), {peak_fma / 1e9:.1f} Gflop/s with FMA; each row against its own "
          f"(before and after: {min(r['peak_before'] for r in rows) / 1e9:.1f}-"
          f"{max(r['peak_after'] for r in rows) / 1e9:.1f} Gflop/s)")
    head = (f"{'problem':8} {'N':>5} {'N_macro':>7} {'|M|':>6} {'flops/it':>9} {'us/it':>7} "
            f"{'us at peak':>10} {'x of peak':>9} {'us match':>8} {'match flops at peak':>19}")
    print(head)
    for r in rows:
        top = r["peak_flops_mul_add"]
        r["us_at_peak"] = r["flops_iteration"] / top * 1e6
        r["times_the_limit"] = r["us_per_iteration"] / r["us_at_peak"]
        r["us_matching_at_peak"] = r["flops_match"] / top * 1e6
        print(f"{r['problem']:8} {r['n_max']:5d} {r['n_macro']:7d} {r['mean_match_set']:6.1f} "
              f"{r['flops_iteration']:9,d} {r['us_per_iteration']:7.1f} {r['us_at_peak']:10.2f} "
              f"{r['times_the_limit']:9.1f} {r['us_matching']:8.1f} {r['us_matching_at_peak']:19.2f}")
    write_json(a.out, {"peak_flops_mul_add": peak_ma, "peak_flops_fma": peak_fma,
                       "loadavg_before": os.getloadavg()[0], "rows": rows})


if __name__ == "__main__":
    main()
