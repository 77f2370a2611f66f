"""Figures 4-6 of the paper: prediction error and population size during learning (Figure 4),
success rate and path efficiency during learning (Figures 5/6), as mean +- one standard deviation
over the runs. They take the aggregates of ``tasks.experiments.arm_runs`` as arguments."""
from __future__ import annotations

import numpy as np

from ._figure import save_figure

__all__ = ["plot_fig4", "plot_fig56"]

def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _band(ax, x, stats, **kw):
    m = np.array([np.nan if v is None else v for v in stats["mean"]], dtype=float)
    s = np.array([np.nan if v is None else v for v in stats["std"]], dtype=float)
    line, = ax.plot(x, m, **kw)
    ax.fill_between(x, m - s, m + s, color=line.get_color(), alpha=0.15, linewidth=0)
    return line


def plot_fig4(agg: dict, path) -> None:
    """One panel per (iterations, compaction) pair: error (log axis, left) and macro-classifiers (right)
    for each train border; a dotted line where compaction starts."""
    plt = _pyplot()
    configs = sorted({(c["iterations_total"], c["compaction"]) for c in agg["curves"]},
                     key=lambda t: (t[0], t[1] if t[1] is not None else -1))
    fig, axes = plt.subplots(1, len(configs), figsize=(6.2 * len(configs), 4.4), squeeze=False)
    for ax, (total, comp), letter in zip(axes[0], configs, "abcdefgh"):
        ax2 = ax.twinx()
        handles = []
        for i, c in enumerate(sorted((c for c in agg["curves"] if (c["iterations_total"], c["compaction"]) == (total,
                                                                                                               comp)),
                                     key=lambda c: c["train_border"])):
            x = np.array(c["iterations"]) / 1000.0
            colour = f"C{i}"
            handles.append(_band(ax, x, c["error"], color=colour,
                                 label=f"pred. error, train border {c['train_border']:g}"))
            handles.append(_band(ax2, x, c["macro"], color=colour, linestyle="--",
                                 label=f"macro-classifiers, border {c['train_border']:g}"))
        ax.set_yscale("log")
        ax.set_xlabel("learning iterations (1000s)")
        arm = agg["curves"][0].get("arm")
        ax.set_ylabel("prediction error (mean |dx|, |dy|)" if arm is None else
                      "prediction error (mean absolute, per hand coordinate)")
        ax2.set_ylabel("macro-classifiers")
        ax2.set_ylim(bottom=0)
        if comp is not None:
            ax.axvline(comp / 1000.0, color="grey", linestyle=":", linewidth=1)
        n = max(c["n_runs"] for c in agg["curves"])
        ax.set_title(f"{'' if arm is None else arm + ': '}({letter}) compaction after "
                     f"{comp // 1000 if comp is not None else '-'}k steps ({n} runs)")
        ax.legend(handles=handles, fontsize=7, loc="upper right")
    fig.tight_layout()
    save_figure(fig, path, dpi=120, bbox_inches=None, facecolor="auto")
    plt.close(fig)


_METHOD_TITLES = {"zero": "one joint zero in turn (Fig. 5)", "transpose": "transpose iteration (Fig. 6)",
                  "pinv": "damped pseudo-inverse (beyond the paper)"}


def plot_fig56(agg: dict, path) -> None:
    """A row per method, a column per test border (wider area first): success rate and path
    efficiency over learning; a dotted line where compaction starts."""
    plt = _pyplot()
    c = agg["config"]
    methods = list(agg["results"])
    borders = sorted(c["test_borders"])
    x = np.array(agg["iterations"]) / 1000.0
    fig, axes = plt.subplots(len(methods), len(borders), figsize=(5.4 * len(borders), 3.6 * len(methods)),
                             squeeze=False, sharex=True)
    for i, method in enumerate(methods):
        for j, b in enumerate(borders):
            ax = axes[i, j]
            r = agg["results"][method][f"{b:g}"]
            _band(ax, x, r["success_rate"], color="C0", marker="o", markersize=3, label="success rate")
            _band(ax, x, r["path_efficiency"], color="C1", marker="s", markersize=3, label="path efficiency")
            if c["compaction"] is not None:
                ax.axvline(c["compaction"] / 1000.0, color="grey", linestyle=":", linewidth=1)
            ax.set_ylim(0, 1.02)
            ax.grid(alpha=0.3)
            area = "wider" if b == borders[0] and len(borders) > 1 else "narrower" if len(borders) > 1 else ""
            ax.set_title(f"{_METHOD_TITLES.get(method, method)}\ntest border {b:g}"
                         + (f" ({area} area)" if area else ""), fontsize=9)
            if i == len(methods) - 1:
                ax.set_xlabel("learning iterations (1000s)")
            if j == 0:
                ax.legend(fontsize=7, loc="lower right")
    arm = f"{c['arm']}: " if c.get("arm") else ""
    fig.suptitle(f"{arm}reaching during learning: train border {c['train_border']:g}, {agg['n_runs']} runs",
                 fontsize=10)
    fig.tight_layout()
    save_figure(fig, path, dpi=120, bbox_inches=None, facecolor="auto")
    plt.close(fig)


