"""``xcsf-experiments continuous`` and ``continuous-curves``: the continuous plant's table and
learning curves (``tasks.experiments.continuous_runs``).

    xcsf-experiments continuous [--arms planar,4dof,7dof,dm_control:reacher] [--methods pinv,oracle,mink]
                                [--rates 25,50,100] [--models results/continuous/models] [--out results/continuous]
    xcsf-experiments continuous-curves [--runs 5] [--iterations 100000] [--eval-every 10000] [--rate 50]
                                       [--out results/continuous-curves]
"""
from __future__ import annotations

import argparse

from tasks.cli._args import integer, positive

__all__ = ["add_parsers", "COMMANDS"]


def _names(text):
    names = [t for t in text.split(",") if t]
    if not names:
        raise argparse.ArgumentTypeError("give at least one name")
    return names


def _rates(text):
    parse = positive("rate")
    return [parse(t) for t in text.split(",") if t]


def add_parsers(sub) -> None:
    from tasks.experiments.continuous_runs import DEFAULT_ARMS, DEFAULT_METHODS, DEFAULT_RATES

    t = sub.add_parser("continuous", help="the continuous plant against the kinematic one: arms x methods x rates")
    t.add_argument("--arms", type=_names, default=list(DEFAULT_ARMS),
                   help="comma-separated arms (planar: the paper's; shipped or other projects' names)")
    t.add_argument("--methods", type=_names, default=list(DEFAULT_METHODS), help="comma-separated methods")
    t.add_argument("--rates", type=_rates, default=list(DEFAULT_RATES), help="control rates, Hz")
    t.add_argument("--seed", type=integer("seed", 0), default=0)
    t.add_argument("--models", default="results/continuous/models",
                   help="where each arm's model is kept (trained once, reused)")
    t.add_argument("--no-progress", action="store_true")
    t.add_argument("--out", default="results/continuous", help="output folder: continuous.json, continuous.md")

    c = sub.add_parser("continuous-curves", help="learning curves: trained kinematically vs in the continuous "
                                                 "plant, both controlled continuously")
    c.add_argument("--runs", type=integer("runs", 1), default=5)
    c.add_argument("--iterations", type=integer("iterations", 1), default=100_000)
    c.add_argument("--eval-every", type=integer("eval-every", 1), default=10_000)
    c.add_argument("--rate", type=positive("rate"), default=50.0, help="control rate, Hz (default 50)")
    c.add_argument("--no-progress", action="store_true")
    c.add_argument("--out", default="results/continuous-curves",
                   help="output folder: continuous_curves.json, continuous_curves.png")


def cmd_continuous(a) -> int:
    from tasks.experiments.continuous_runs import format_plant_table, plant_table
    from xcsf._files import atomic_write, check_output_folder

    out = check_output_folder(a.out, "--out")
    result = plant_table(a.arms, a.methods, a.rates, models=a.models, seed=a.seed, progress=not a.no_progress,
                         out=out / "continuous.json")
    table = format_plant_table(result)
    atomic_write(out / "continuous.md", lambda f: f.write((table + "\n").encode()))
    print(table)
    print(f"wrote {out / 'continuous.json'} and {out / 'continuous.md'}")
    return 0


def cmd_continuous_curves(a) -> int:
    from tasks.experiments.continuous_runs import format_curves, learning_curves
    from tasks.plots.continuous import plot_continuous_curves
    from xcsf._files import check_output_folder

    out = check_output_folder(a.out, "--out")
    result = learning_curves(a.runs, a.iterations, a.eval_every, a.rate, out=out / "continuous_curves.json",
                             progress=not a.no_progress)
    plot_continuous_curves(result, out / "continuous_curves.png")
    print(format_curves(result))
    print(f"wrote {out / 'continuous_curves.json'} and {out / 'continuous_curves.png'}")
    return 0


COMMANDS = {"continuous": cmd_continuous, "continuous-curves": cmd_continuous_curves}
