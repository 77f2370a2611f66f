"""Figures 1-3 of the paper: the function experiments' error and population curves (Figure 2) and
the conditions of a population as ellipses over [0, 1]^2 (Figures 1 and 3). They take the records
and aggregates of ``tasks.experiments.function_runs`` as arguments."""
from __future__ import annotations

from ._figure import save_figure

#: The paper draws each condition at 20% of its size.
ELLIPSE_SCALE = 0.2

__all__ = ["plot_figure2", "ellipse_params", "draw_conditions", "plot_figure1", "plot_figure3"]

def plot_figure2(agg: dict, path, n_max: int, compaction=None, eps0=0.01, functions=("f1", "f2", "f3"),
                 ms=(1, 2, 3), amplitudes=(1.0, 2.0)):
    """One panel per function ((a) f1, (b) f2, (c) f3): error (solid) and macro-classifiers / N
    (dashed) on one log axis against learning iterations, one colour per (m, a)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.lines import Line2D

    fig, axes = plt.subplots(1, len(functions), figsize=(5 * len(functions), 4.6), sharey=True, squeeze=False)
    axes = axes[0]
    colours = {(m, a): plt.cm.tab10(i) for i, (m, a) in
               enumerate((m, a) for a in amplitudes for m in ms)}
    for ax, f, letter in zip(axes, functions, "abcdefgh"):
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
               for a in amplitudes for m in ms]
    handles += [Line2D([], [], color="k", ls="-", label="error"),
                Line2D([], [], color="k", ls="--", label="macro / N"),
                Line2D([], [], color="0.75", ls="-", label=f"eps0 = {eps0:g}")]
    if compaction is not None:
        handles.append(Line2D([], [], color="0.6", ls=":", label="compaction starts"))
    fig.legend(handles=handles, loc="lower center", ncol=len(handles), fontsize=8, frameon=False)
    fig.tight_layout(rect=(0, 0.07, 1, 1))
    save_figure(fig, path, dpi=90, bbox_inches=None, facecolor="auto")
    plt.close(fig)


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
    save_figure(fig, path, dpi=110, bbox_inches=None, facecolor="auto")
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
    save_figure(fig, path, dpi=80, bbox_inches=None, facecolor="auto")
    plt.close(fig)


