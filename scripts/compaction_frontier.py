"""How far each kind of compaction cuts the population, and what it costs in error, as its
knobs turn: the screen behind the README's choice of the default (``compaction='matching'``).

One run per configuration goes to the switch (400k, seed 0, N = 6400, the runs of
``xcsf-experiments compaction``); from a copy of it, each setting compacts for the remaining 100k
iterations with some learning parameters changed at the switch (``xcsf.retune``: ``eps0``, ``tau``,
``theta_ga``; ``n_closest``, the size of the GA's part of the match set in the ``-ga`` kinds).
Printed as a table and saved as JSON:

    python scripts/compaction_frontier.py --out docs/compaction/frontier
"""
from __future__ import annotations

import argparse
import copy
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from tasks.experiments import function_runs as fr
from tasks.experiments.functions import get_function
from xcsf._files import write_json
from xcsf.retune import set_learning_params

CONFIGS = {"f1 m=1 a=1": ("f1", 1, 1.0), "f1 m=3 a=2": ("f1", 3, 2.0), "f2 m=1 a=1": ("f2", 1, 1.0),
           "f3 m=2 a=1": ("f3", 2, 1.0)}
#: (kind, knobs changed at the switch)
SETTINGS = [("matching", {}), ("matching", {"tau": 1.0}), ("matching", {"theta_ga": 0}),
            ("matching", {"eps0": 0.007}), ("matching", {"eps0": 0.005}),
            ("nearest-ga", {}), ("nearest-ga", {"theta_ga": 0}),
            ("accurate-ga", {}), ("accurate-ga", {"n_closest": 40}), ("accurate-ga", {"n_closest": 80}),
            ("closest", {})]


def _spec(function, m, a, seed, iterations=500_000, switch=400_000):
    return fr.RunSpec(function=function, k=3, m=m, a=a, b=1.0, seed=seed, iterations=iterations,
                      compaction_iteration=switch, eval_every=5000)


def to_switch(spec):
    """The run of ``spec`` up to its switch (evaluated every 5000): the state and the test set."""
    test, state = fr.fresh_state(spec)
    stops = list(range(spec.eval_every, spec.compaction_iteration + 1, spec.eval_every))
    fr._advance(spec, get_function(spec.function), test, state, stops)
    return state, test


def compact(spec, state, test, kind, knobs, every=10_000) -> dict:
    """From a copy of the switch's ``state``: compact the ``kind`` way with ``knobs`` to the end."""
    state = copy.deepcopy(state)
    model = state["model"]
    set_learning_params(model, compaction=kind, **knobs)
    before = (state["curves"]["test_error"][-1], state["curves"]["macro"][-1], *_averaging(model, test[0]))
    tail = fr.RunSpec(**{**spec.to_dict(), "eval_every": every})
    fr._advance(tail, get_function(spec.function), test, state,
                list(range(spec.compaction_iteration + every, spec.iterations + 1, every)))
    overlap, classifier_error = _averaging(model, test[0])
    return {"error_switch": before[0], "macro_switch": before[1], "overlap_switch": before[2],
            "classifier_error_switch": before[3], "error_final": state["curves"]["test_error"][-1],
            "macro_final": model.n_macro_, "unmatched_final": float(np.mean(model.match_counts(test[0]) == 0)),
            "overlap_final": overlap, "classifier_error_final": classifier_error}


def _averaging(model, contexts):
    """What the system prediction averages: the mean number of conditions that contain a test input,
    and the classifiers' mean error estimate (per micro-classifier)."""
    c = model.classifiers()
    error, num = np.asarray(c["error"]), np.asarray(c["numerosity"])
    return float(np.mean(model.match_counts(contexts))), float((error * num).sum() / num.sum())


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--configs", nargs="+", choices=list(CONFIGS), default=list(CONFIGS))
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out", default="results/compaction_frontier", help="writes OUT.json and OUT.md")
    args = p.parse_args(argv)
    rows = []
    for label in args.configs:
        spec = _spec(*CONFIGS[label], seed=args.seed)
        state, test = to_switch(spec)
        for kind, knobs in SETTINGS:
            r = compact(spec, state, test, kind, knobs)
            rows.append({"configuration": label, "compaction": kind, "knobs": knobs, "n_max": spec.n_max, **r})
            print(_line(rows[-1]), flush=True)
    head = ("| configuration | compaction | knobs at the switch | error at switch | final error | change | final macro "
            "| cut (of N) | unmatched | conditions per input | classifier error |")
    table = "\n".join([head, "|" + "---|" * 11] + [_line(r) for r in rows])
    write_json(Path(args.out + ".json"), {"seed": args.seed, "rows": rows}, make_folder=True)
    Path(args.out + ".md").write_text(table + "\n")
    print(table)
    return 0


def _line(r) -> str:
    knobs = ", ".join(f"{k}={v:g}" for k, v in r["knobs"].items()) or "-"
    change = r["error_final"] / r["error_switch"] - 1.0
    return (f"| {r['configuration']} | {r['compaction']} | {knobs} | {r['error_switch']:.5f} | {r['error_final']:.5f} "
            f"| {100 * change:+.0f}% | {r['macro_final']} | {100 * (1 - r['macro_final'] / r['n_max']):.1f}% "
            f"| {100 * r['unmatched_final']:.2f}% | {r['overlap_switch']:.0f} -> {r['overlap_final']:.1f} "
            f"| {r['classifier_error_switch']:.4f} -> {r['classifier_error_final']:.4f} |")


if __name__ == "__main__":
    sys.exit(main())
