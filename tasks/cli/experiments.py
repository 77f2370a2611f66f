"""``xcsf-experiments``: reproduce the paper's figures (Butz & Herbort, GECCO 2008).

    xcsf-experiments figure13 [--iterations 500000] [--compaction-iteration 400000] [--snapshot 380000]
                              [--n-max 6400] [--seed 0] [--out results/figure13]
    xcsf-experiments figure2  [--runs 20] [--iterations 500000] [--compaction-iteration 400000]
                              [--compaction KIND] [--n-max 6400] [--jobs J] [--backend process|serial|dask]
                              [--address ADDR] [--out results/figure2]
    xcsf-experiments figure4  [--runs 10] [--iterations N ...] [--compaction-iteration N ...] [--out results/fig4]
    xcsf-experiments figure56 [--runs 10] [--iterations 120000] [--compaction-iteration 100000] [--out results/fig56]
    xcsf-experiments figure7  --model MODEL --method M [--out renders/figure7.png]
    xcsf-experiments compaction [--compaction K1,K2] [--runs 3] [--arm-runs 3] [--configs f2:1:2,...]
                                [--eval-every 5000] [--runs-out DIR] [--jobs 2] [--out results/compaction]
    xcsf-experiments continuous [--arms A,B] [--methods M,N] [--rates 25,50,100] [--out results/continuous]
    xcsf-experiments continuous-curves [--runs 5] [--iterations 100000] [--eval-every 10000] [--out ...]

``figure2``: n = 3 condition dimensions, m = 1..3, a = 1 and 2, b = 1, for each of f1, f2, f3
(18 configurations x runs). Writes one JSON per run under ``OUT/runs/`` (a rerun resumes), the
averages as ``OUT/figure2.json``, the plot ``OUT/figure2.png`` and prints a table.

``figure13``: n = 2; f1 (m = 1, a = 1, b = 1), f3 with m = 1 (b = 2 pi) and f3 with m = 2 (b = 1).
Keeps the populations at the snapshot iteration (before compaction) and at the end, and draws the
condition ellipses at 20% of their size over [0, 1]^2: ``OUT/figure1.png`` (f1 before and after
compaction) and ``OUT/figure3.png`` (f3, m = 1 and m = 2, after compaction on top, before below).

``figure4`` and ``figure56``: the arm's Figure 4 (prediction error and population size during
learning) and Figures 5/6 (success rate and path efficiency during learning) of
``tasks.experiments.arm_runs``, written as ``OUT/fig4.json``/``.png`` and ``OUT/fig56.json``/``.png``.
``figure7``: the Figure 7 still (arm postures along the trajectories to the inner and outer goals).

Flags carry ``xcsf.XCSF``'s parameter names: ``--compaction`` is the compaction kind,
``--compaction-iteration`` the iteration at which it starts; a sweep runs on a ``--backend``.
"""
from __future__ import annotations

import argparse
import math
import os
import sys

# MuJoCo needs no GL context for these figures (Figure 7 is drawn by matplotlib)
os.environ.setdefault("MUJOCO_GL", "disable")

from tasks.cli import arm_figures, continuous_figures  # noqa: E402
from tasks.cli._args import Parser, UsageError, add_compaction_options, integer, renamed_option, run_command  # noqa: E402
from tasks.cli._inputs import out_folder  # noqa: E402
from tasks.experiments.compaction_compare import FIG2_CONFIGS, compare  # noqa: E402
from tasks.experiments.function_runs import BACKENDS, RunSpec, aggregate, run_sweep  # noqa: E402
from tasks.plots.functions import plot_figure1, plot_figure2, plot_figure3  # noqa: E402
from xcsf._files import write_json  # noqa: E402
from xcsf.estimator import COMPACTION_KINDS, XCSF  # noqa: E402

PROG = "xcsf-experiments"

FIG2_FUNCTIONS = ("f1", "f2", "f3")
FIG2_M = (1, 2, 3)
FIG2_A = (1.0, 2.0)
def build_parser() -> Parser:
    p = Parser(prog=PROG,
                description="Reproduce the function experiments of Butz & Herbort (GECCO 2008).")
    sub = p.add_subparsers(dest="command", metavar="{figure13,figure2,figure4,figure56,figure7,compaction,"
                                                   "continuous,continuous-curves}", parser_class=Parser)
    sub.required = True

    def common(sp, iterations=500_000, compaction=400_000, out="results/figure2"):
        sp.add_argument("--iterations", type=integer("--iterations", 1), default=iterations,
                        help="learning iterations per run (default %(default)s)")
        add_compaction_options(sp, compaction)
        sp.add_argument("--n-max", type=integer("--n-max", 1), default=6400,
                        help="population size N in micro-classifiers (default %(default)s)")
        sp.add_argument("--eval-every", type=integer("--eval-every", 1), default=1000,
                        help="evaluate the test error every this many iterations (default %(default)s)")
        sp.add_argument("--n-test", type=integer("--n-test", 1), default=1000,
                        help="size of the fixed test set (default %(default)s)")
        sp.add_argument("--jobs", type=integer("--jobs", 1), default=None,
                        help="parallel runs (default: all cores)")
        sp.add_argument("--backend", choices=BACKENDS, default="process",
                        help="where runs execute (default %(default)s)")
        renamed_option(sp, "--engine", "--backend")
        renamed_option(sp, "--kind", "--compaction")
        sp.add_argument("--address", default=None,
                        help="scheduler address of a Dask cluster (default: start a local one)")
        sp.add_argument("--out", default=out, help="output folder (default %(default)s)")
        sp.add_argument("--no-progress", action="store_true", help="no progress bar")

    f2 = sub.add_parser("figure2", help="Figure 2: error and population size in f1, f2, f3")
    f2.add_argument("--runs", type=integer("--runs", 1), default=20,
                    help="runs (seeds 0..runs-1) per configuration (default %(default)s)")
    f2.add_argument("--seed0", type=integer("--seed0", 0), default=0, help="first seed")
    common(f2)

    cc = sub.add_parser("compaction", help="the kinds of compaction compared on Figure 2 and Figure 4")
    cc.add_argument("--compaction", type=kinds, default=list(COMPACTION_KINDS), metavar="KIND,KIND",
                    help="comma-separated compaction kinds (default: all of %(default)s)")
    renamed_option(cc, "--kinds", "--compaction")
    cc.add_argument("--runs", type=integer("--runs", 0), default=3, help="seeds per function configuration")
    cc.add_argument("--arm-runs", type=integer("--arm-runs", 0), default=3,
                    help="seeds per Figure 4 configuration (train border 0.1; 0: no arm runs)")
    cc.add_argument("--configs", type=configurations, default=list(FIG2_CONFIGS),
                    help="function:m:a,... (default: Figure 2's 18)")
    cc.add_argument("--jobs", type=integer("--jobs", 1), default=2, help="parallel work items")
    cc.add_argument("--eval-every", type=integer("--eval-every", 1), default=5000,
                    help="evaluate the function runs' test error every this many iterations (default %(default)s; "
                         "1000 makes them Figure 2's runs)")
    cc.add_argument("--runs-out", default=None,
                    help="also save every function run here as Figure 2's per-run file (with --eval-every 1000, "
                         "`figure2 --compaction K --out D` takes those in D/runs as its own)")
    cc.add_argument("--no-progress", action="store_true", help="no progress bar")
    cc.add_argument("--out", default="results/compaction", help="output folder (default %(default)s)")

    f13 = sub.add_parser("figure13", help="Figures 1 and 3: condition ellipses (n = 2)")
    f13.add_argument("--snapshot", type=integer("--snapshot", 1), default=380_000,
                     help="iteration of the 'before compaction' population (default %(default)s)")
    f13.add_argument("--seed", type=integer("--seed", 0), default=0, help="run seed")
    common(f13, out="results/figure13")
    arm_figures.add_parsers(sub)
    continuous_figures.add_parsers(sub)
    return p


def kinds(text):
    """An argparse type: comma-separated names of ``xcsf.estimator.COMPACTION_KINDS``."""
    names = [t for t in text.split(",") if t]
    bad = [n for n in names if n not in COMPACTION_KINDS]
    if bad or not names:
        raise argparse.ArgumentTypeError(f"unknown compaction kind(s) {bad}: choose from {COMPACTION_KINDS}")
    return names


def configurations(text):
    """An argparse type: ``function:m:a,...`` (``f2:1:2``)."""
    out = []
    for part in (t for t in text.split(",") if t):
        try:
            f, m, a = part.split(":")
            RunSpec(function=f, m=int(m), a=float(a), k=3)   # checks the function and m
            out.append((f, int(m), float(a)))
        except ValueError as exc:
            raise argparse.ArgumentTypeError(f"bad configuration {part!r} (function:m:a): {exc}") from None
    return out


def cmd_compaction(args) -> int:
    out = out_folder(args.out)  # before any work (these commands read no file)
    res = compare(out, args.compaction, args.configs, range(args.runs), arm_seeds=range(args.arm_runs), jobs=args.jobs,
                  progress=not args.no_progress, runs_out=args.runs_out, eval_every=args.eval_every)
    print(res["table"])
    print(f"wrote {out / 'compaction.json'} and {out / 'compaction.md'}")
    return 0


def _starts(args):
    """The compaction iteration of a run of ``--iterations`` (None: never, also when it is beyond the run)."""
    c = args.compaction_iteration
    return c if c is not None and c < args.iterations else None


# ---------------------------------------------------------------------------------------- figure 2
def figure2_specs(runs, iterations, compaction, n_max, eval_every=1000, n_test=1000, seed0=0, kind=None):
    """Figure 2's runs; ``kind`` (the compaction kind, None: XCSF's default) is part of each spec,
    so runs of another kind saved in the same folder are not taken for these."""
    params = {"compaction": XCSF().compaction if kind is None else kind}
    return [RunSpec(function=f, k=3, m=m, a=a, b=1.0, n_max=n_max, iterations=iterations,
                    compaction_iteration=compaction, eval_every=eval_every, n_test=n_test, seed=s,
                    params=params)
            for f in FIG2_FUNCTIONS for m in FIG2_M for a in FIG2_A
            for s in range(seed0, seed0 + runs)]


def figure2_table(agg: dict) -> str:
    """Final error and macro size per configuration, with both just before compaction starts."""
    head = (f"{'configuration':<22} {'runs':>4} {'error before':>12} {'final error':>12} "
            f"{'macro before':>12} {'final macro':>11} {'final micro':>11}")
    lines = [head, "-" * len(head)]
    for e in agg["configs"]:
        comp = e.get("compaction") or {}
        before = comp.get("macro_before")
        err_before = comp.get("error_before")
        lines.append(
            f"{e['label']:<22} {e['n_runs']:>4} "
            f"{'-' if err_before is None else f'{err_before:.5f}':>12} "
            f"{e['final']['test_error']:>12.5f} "
            f"{'-' if before is None else f'{before:.1f}':>12} "
            f"{e['final']['macro']:>11.1f} {e['final']['micro']:>11.1f}")
    return "\n".join(lines)


def cmd_figure2(args) -> int:
    out = out_folder(args.out)  # before any work (these commands read no file)
    compaction = _starts(args)
    specs = figure2_specs(args.runs, args.iterations, compaction, args.n_max,
                          args.eval_every, args.n_test, args.seed0, args.compaction)
    records = run_sweep(specs, out / "runs", backend=args.backend, address=args.address,
                        jobs=args.jobs, progress=not args.no_progress, desc="figure2 runs")
    agg = aggregate(records)
    agg["settings"] = {"runs": args.runs, "iterations": args.iterations, "compaction": compaction,
                       "kind": specs[0].params[0][1],
                       "n_max": args.n_max, "eval_every": args.eval_every, "n_test": args.n_test,
                       "k": 3, "b": 1.0, "seeds": list(range(args.seed0, args.seed0 + args.runs))}
    write_json(out / "figure2.json", agg, compact=True, make_folder=True)
    plot_figure2(agg, out / "figure2.png", args.n_max, compaction, functions=FIG2_FUNCTIONS, ms=FIG2_M,
                 amplitudes=FIG2_A)
    print(figure2_table(agg))
    print(f"wrote {out / 'figure2.json'} and {out / 'figure2.png'} ({len(records)} runs in {out / 'runs'})")
    return 0


# ---------------------------------------------------------------------------------------- figures 1, 3
FIG13_RUNS = (("f1", 1, 1.0), ("f3", 1, 2 * math.pi), ("f3", 2, 1.0))


def figure13_specs(iterations, compaction, snapshot, n_max, seed, eval_every=1000, n_test=1000, kind=None):
    params = {"compaction": XCSF().compaction if kind is None else kind}
    return [RunSpec(function=f, k=2, m=m, a=1.0, b=b, n_max=n_max, iterations=iterations,
                    compaction_iteration=compaction, eval_every=eval_every, n_test=n_test,
                    seed=seed, snapshots=(snapshot,), keep_final_population=True, params=params)
            for f, m, b in FIG13_RUNS]


def cmd_figure13(args) -> int:
    if args.snapshot > args.iterations:
        raise UsageError(f"--snapshot ({args.snapshot}) must not exceed --iterations ({args.iterations})")
    out = out_folder(args.out)  # before any work (these commands read no file)
    compaction = _starts(args)
    specs = figure13_specs(args.iterations, compaction, args.snapshot, args.n_max, args.seed,
                           args.eval_every, args.n_test, args.compaction)
    records = run_sweep(specs, out / "runs", backend=args.backend, address=args.address,
                        jobs=args.jobs, progress=not args.no_progress, desc="figure1/3 runs")
    f1_rec, f3_m1, f3_m2 = records
    plot_figure1(f1_rec, out / "figure1.png")
    plot_figure3(f3_m1, f3_m2, out / "figure3.png")
    summary = {"settings": {"iterations": args.iterations, "compaction": compaction,
                            "snapshot": args.snapshot, "n_max": args.n_max, "seed": args.seed},
               "runs": []}
    for rec in records:
        snap = str(rec["spec"]["snapshots"][0])
        summary["runs"].append({
            "name": rec["name"], "function": rec["spec"]["function"], "m": rec["spec"]["m"],
            "b": rec["spec"]["b"], "final_error": rec["final"]["test_error"],
            "macro_snapshot": len(rec["populations"][snap]["center"]),
            "macro_final": rec["final"]["macro"], "compaction": rec["compaction"]})
    write_json(out / "figure13.json", summary, compact=True, make_folder=True)
    for r in summary["runs"]:
        print(f"{r['function']} m={r['m']} b={r['b']:.4g}: final error {r['final_error']:.5f}, "
              f"macro {r['macro_snapshot']} at the snapshot -> {r['macro_final']} at the end")
    print(f"wrote {out / 'figure1.png'}, {out / 'figure3.png'} and {out / 'figure13.json'}")
    return 0


COMMANDS = {"figure13": cmd_figure13, "figure2": cmd_figure2, "compaction": cmd_compaction, **arm_figures.COMMANDS,
            **continuous_figures.COMMANDS}


def main(argv=None) -> int:
    """Entry point of ``xcsf-experiments``; returns the exit status (0 on success)."""
    return run_command(PROG, build_parser(), COMMANDS, argv,
                       interrupted_note=" (finished runs are saved; rerun to resume)")


if __name__ == "__main__":
    sys.exit(main())
