"""``xcsf-experiments``: reproduce the function experiments of Butz & Herbort (2008), Figures 1-3.

    xcsf-experiments figure2  [--runs 20] [--iterations 500000] [--compaction 400000]
                              [--n-max 6400] [--jobs J] [--engine process|dask|ray]
                              [--address ADDR] [--out results/figure2]
    xcsf-experiments figure13 [--iterations 500000] [--compaction 400000] [--snapshot 380000]
                              [--n-max 6400] [--seed 0] [--out results/figure13]

``figure2``: n = 3 condition dimensions, m = 1..3, a = 1 and 2, b = 1, for each of f1, f2, f3
(18 configurations x runs). Writes one JSON per run under ``OUT/runs/`` (a rerun resumes), the
averages as ``OUT/figure2.json``, the plot ``OUT/figure2.png`` and prints a table.

``figure13``: n = 2; f1 (m = 1, a = 1, b = 1), f3 with m = 1 (b = 2 pi) and f3 with m = 2 (b = 1).
Keeps the populations at the snapshot iteration (before compaction) and at the end, and draws the
condition ellipses at 20% of their size over [0, 1]^2: ``OUT/figure1.png`` (f1 before and after
compaction) and ``OUT/figure3.png`` (f3, m = 1 and m = 2, after compaction on top, before below).
"""
from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

from xcsf._files import write_json

from .experiments import ENGINES, RunSpec, aggregate, run_sweep

FIG2_FUNCTIONS = ("f1", "f2", "f3")
FIG2_M = (1, 2, 3)
FIG2_A = (1.0, 2.0)
ELLIPSE_SCALE = 0.2


class _Parser(argparse.ArgumentParser):
    """argparse that reports a bad argument as one line on stderr (exit status 2)."""

    def error(self, message):
        self.exit(2, f"{self.prog}: error: {message}\n")


def _int(name, minimum):
    """An argparse type: an integer >= ``minimum`` (as ``tasks.cli._int``, which this module does
    not import: that one sets up MuJoCo, which the function experiments never use)."""
    def parse(text):
        try:
            v = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{name} must be an integer, got {text!r}") from None
        if v < minimum:
            raise argparse.ArgumentTypeError(f"{name} must be >= {minimum}, got {v}")
        return v
    return parse


def build_parser() -> argparse.ArgumentParser:
    p = _Parser(prog="xcsf-experiments",
                description="Reproduce the function experiments of Butz & Herbort (GECCO 2008).")
    sub = p.add_subparsers(dest="command", metavar="{figure2,figure13}", parser_class=_Parser)
    sub.required = True

    def common(sp, iterations=500_000, compaction=400_000, out="results/figure2"):
        sp.add_argument("--iterations", type=_int("--iterations", 1), default=iterations,
                        help="learning iterations per run (default %(default)s)")
        sp.add_argument("--compaction", type=_int("--compaction", 0), default=compaction,
                        help="iteration at which compaction starts (default %(default)s)")
        sp.add_argument("--n-max", type=_int("--n-max", 1), default=6400,
                        help="population size N in micro-classifiers (default %(default)s)")
        sp.add_argument("--eval-every", type=_int("--eval-every", 1), default=1000,
                        help="evaluate the test error every this many iterations (default %(default)s)")
        sp.add_argument("--n-test", type=_int("--n-test", 1), default=1000,
                        help="size of the fixed test set (default %(default)s)")
        sp.add_argument("--jobs", type=_int("--jobs", 1), default=None,
                        help="parallel runs (default: all cores)")
        sp.add_argument("--engine", choices=[e for e in ENGINES], default="process",
                        help="where runs execute (default %(default)s)")
        sp.add_argument("--address", default=None,
                        help="scheduler address of a Dask or Ray cluster (default: start a local one)")
        sp.add_argument("--out", default=out, help="output folder (default %(default)s)")
        sp.add_argument("--no-progress", action="store_true", help="no progress bar")

    f2 = sub.add_parser("figure2", help="Figure 2: error and population size in f1, f2, f3")
    f2.add_argument("--runs", type=_int("--runs", 1), default=20,
                    help="runs (seeds 0..runs-1) per configuration (default %(default)s)")
    f2.add_argument("--seed0", type=_int("--seed0", 0), default=0, help="first seed")
    common(f2)

    f13 = sub.add_parser("figure13", help="Figures 1 and 3: condition ellipses (n = 2)")
    f13.add_argument("--snapshot", type=_int("--snapshot", 1), default=380_000,
                     help="iteration of the 'before compaction' population (default %(default)s)")
    f13.add_argument("--seed", type=_int("--seed", 0), default=0, help="run seed")
    common(f13, out="results/figure13")
    return p


# ---------------------------------------------------------------------------------------- figure 2
def figure2_specs(runs, iterations, compaction, n_max, eval_every=1000, n_test=1000, seed0=0):
    return [RunSpec(function=f, k=3, m=m, a=a, b=1.0, n_max=n_max, iterations=iterations,
                    compaction_iteration=compaction, eval_every=eval_every, n_test=n_test, seed=s)
            for f in FIG2_FUNCTIONS for m in FIG2_M for a in FIG2_A
            for s in range(seed0, seed0 + runs)]


def plot_figure2(agg: dict, path, n_max: int, compaction=None, eps0=0.01):
    """Three panels (a) f1, (b) f2, (c) f3: error (solid) and macro-classifiers / N (dashed) on
    one log axis against learning iterations, one colour per (m, a)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.lines import Line2D

    fig, axes = plt.subplots(1, 3, figsize=(15, 4.6), sharey=True)
    colours = {(m, a): plt.cm.tab10(i) for i, (m, a) in
               enumerate((m, a) for a in FIG2_A for m in FIG2_M)}
    for ax, f, letter in zip(axes, FIG2_FUNCTIONS, "abc"):
        for entry in agg["configs"]:
            c = entry["config"]
            if c["function"] != f:
                continue
            col = colours.get((c["m"], c["a"]), "k")
            its = [i / 1000 for i in entry["iterations"]]
            lw = 2.4 - 0.6 * (c["m"] - 1)   # wider for smaller m: curves that coincide stay visible
            ax.plot(its, entry["test_error"]["mean"], "-", color=col, lw=lw)
            ax.plot(its, [v / n_max for v in entry["macro"]["mean"]], "--", color=col, lw=lw * 0.8)
        ax.set_yscale("log")
        if compaction is not None:
            ax.axvline(compaction / 1000, color="0.6", ls=":", lw=1)
        ax.axhline(eps0, color="0.75", ls="-", lw=0.8)
        ax.set_xlabel("learning iterations (1000s)")
        n_runs = sorted({e["n_runs"] for e in agg["configs"] if e["config"]["function"] == f})
        runs = "/".join(str(n) for n in n_runs)
        ax.set_title(f"({letter}) XCSF in ${f[0]}_{{{f[1]},m}}^{{3,2}}$ (avg. of {runs} runs)")
        ax.grid(True, which="major", alpha=0.3)
    axes[0].set_ylabel(f"mean abs. error (solid), macro-classifiers / {n_max} (dashed)")
    handles = [Line2D([], [], color=colours[(m, a)], lw=2.4 - 0.6 * (m - 1), label=f"m={m}, a={a:g}")
               for a in FIG2_A for m in FIG2_M]
    handles += [Line2D([], [], color="k", ls="-", label="error"),
                Line2D([], [], color="k", ls="--", label="macro / N"),
                Line2D([], [], color="0.75", ls="-", label=f"eps0 = {eps0:g}")]
    if compaction is not None:
        handles.append(Line2D([], [], color="0.6", ls=":", label="compaction starts"))
    fig.legend(handles=handles, loc="lower center", ncol=len(handles), fontsize=8, frameon=False)
    fig.tight_layout(rect=(0, 0.07, 1, 1))
    fig.savefig(path, dpi=90)
    plt.close(fig)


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
    out = Path(args.out)
    compaction = args.compaction if args.compaction < args.iterations else None
    specs = figure2_specs(args.runs, args.iterations, compaction, args.n_max,
                          args.eval_every, args.n_test, args.seed0)
    records = run_sweep(specs, out / "runs", engine=args.engine, address=args.address,
                        jobs=args.jobs, progress=not args.no_progress, desc="figure2 runs")
    agg = aggregate(records)
    agg["settings"] = {"runs": args.runs, "iterations": args.iterations, "compaction": compaction,
                       "n_max": args.n_max, "eval_every": args.eval_every, "n_test": args.n_test,
                       "k": 3, "b": 1.0, "seeds": list(range(args.seed0, args.seed0 + args.runs))}
    write_json(out / "figure2.json", agg, compact=True, make_folder=True)
    plot_figure2(agg, out / "figure2.png", args.n_max, compaction)
    print(figure2_table(agg))
    print(f"wrote {out / 'figure2.json'} and {out / 'figure2.png'} ({len(records)} runs in {out / 'runs'})")
    return 0


# ---------------------------------------------------------------------------------------- figures 1, 3
FIG13_RUNS = (("f1", 1, 1.0), ("f3", 1, 2 * math.pi), ("f3", 2, 1.0))


def figure13_specs(iterations, compaction, snapshot, n_max, seed, eval_every=1000, n_test=1000):
    return [RunSpec(function=f, k=2, m=m, a=1.0, b=b, n_max=n_max, iterations=iterations,
                    compaction_iteration=compaction, eval_every=eval_every, n_test=n_test,
                    seed=seed, snapshots=(snapshot,), keep_final_population=True)
            for f, m, b in FIG13_RUNS]


def ellipse_params(population: dict, scale=ELLIPSE_SCALE):
    """``(centres, widths, heights, angles_deg)`` of a 2-D population's condition ellipses at
    ``scale`` of their size, for matplotlib (full axis lengths; angle of the first axis).

    A classifier matches where ``||diag(1/s) R^T (x - c)|| < 1``: its ellipse has semi-axes
    ``s_i`` along the columns of ``R``, so its angle is that of ``R[:, 0]``.
    """
    import numpy as np

    c = np.asarray(population["center"], float).reshape(-1, 2)
    s = np.asarray(population["stretch"], float).reshape(-1, 2)
    r = np.asarray(population["rotation"], float).reshape(-1, 2, 2)
    angles = np.degrees(np.arctan2(r[:, 1, 0], r[:, 0, 0]))
    return c, 2 * scale * s[:, 0], 2 * scale * s[:, 1], angles


def draw_conditions(ax, population: dict, scale=ELLIPSE_SCALE, title=None):
    """The condition ellipses of a 2-D population at ``scale`` of their size over [0, 1]^2."""
    from matplotlib.collections import EllipseCollection

    c, w, h, angles = ellipse_params(population, scale)
    if len(c):
        # thousands of overlapping outlines: thin and translucent, so that density stays readable
        lw, alpha = (0.5, 0.8) if len(c) <= 1500 else (0.15, 0.35)
        coll = EllipseCollection(w, h, angles, units="xy", offsets=c, offset_transform=ax.transData,
                                 facecolors="none", edgecolors="C0", linewidths=lw, alpha=alpha)
        ax.add_collection(coll)
    ax.set_xlim(0, 1)
    ax.set_ylim(0, 1)
    ax.set_aspect("equal")
    ax.set_xlabel("$x_1$")
    ax.set_ylabel("$x_2$")
    if title:
        ax.set_title(title, fontsize=9)


def _panel_title(label, when, rec, key):
    pop = rec["populations"][key]
    it = rec["spec"]["iterations"] if key == "final" else int(key)
    return f"{label}, {when} ({it // 1000}k l.it.)\n{len(pop['center'])} classifiers"


def plot_figure1(rec, path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    snap = str(rec["spec"]["snapshots"][0])
    fig, axes = plt.subplots(1, 2, figsize=(9, 4.6))
    for ax, key, when in ((axes[0], snap, "before compaction"), (axes[1], "final", "after compaction")):
        draw_conditions(ax, rec["populations"][key], title=_panel_title("$f_1$ (n=2, m=1)", when, rec, key))
    fig.suptitle("Figure 1: classifier conditions (20% of their size) in $f_1$", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def plot_figure3(rec_m1, rec_m2, path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, 2, figsize=(9, 9))
    labels = (("$f_3$ (n=2, m=1, b=2$\\pi$)", rec_m1), ("$f_3$ (n=2, m=2, b=1)", rec_m2))
    for col, (label, rec) in enumerate(labels):
        snap = str(rec["spec"]["snapshots"][0])
        draw_conditions(axes[0, col], rec["populations"]["final"],
                        title=_panel_title(label, "after compaction", rec, "final"))
        draw_conditions(axes[1, col], rec["populations"][snap],
                        title=_panel_title(label, "before compaction", rec, snap))
    fig.suptitle("Figure 3: classifier conditions (20% of their size) in $f_3$", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=80)
    plt.close(fig)


def cmd_figure13(args) -> int:
    if args.snapshot > args.iterations:
        raise _UsageError(f"--snapshot ({args.snapshot}) must not exceed --iterations ({args.iterations})")
    out = Path(args.out)
    compaction = args.compaction if args.compaction < args.iterations else None
    specs = figure13_specs(args.iterations, compaction, args.snapshot, args.n_max, args.seed,
                           args.eval_every, args.n_test)
    records = run_sweep(specs, out / "runs", engine=args.engine, address=args.address,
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


class _UsageError(Exception):
    pass


def main(argv=None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        if args.command == "figure2":
            return cmd_figure2(args)
        return cmd_figure13(args)
    except (_UsageError, ValueError, ImportError, RuntimeError, OSError) as exc:
        msg = " ".join(str(exc).split())
        print(f"xcsf-experiments {args.command}: error: {msg}", file=sys.stderr)
        return 2 if isinstance(exc, _UsageError) else 1
    except KeyboardInterrupt:
        print(f"xcsf-experiments {args.command}: interrupted (finished runs are saved; rerun to "
              f"resume)", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
