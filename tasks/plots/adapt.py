"""The curves of ``xcsf-arm adapt``: success rate, path efficiency and prediction error against the
movements made since the body changed, one line per condition (mean over the seeds, min to max
shaded). Takes what ``tasks.experiments.adapt_runs.adapt_experiment`` returns."""
from __future__ import annotations

import numpy as np

from ._figure import new_figure, save_figure

__all__ = ["plot_adapt"]

_LABELS = {"learning": "learning while acting", "frozen": "no learning after the change",
           "scratch_acting": "from scratch, learning while acting", "scratch_babbling": "from scratch, babbling"}
_COLOURS = {"learning": "tab:blue", "frozen": "tab:gray", "scratch_acting": "tab:orange",
            "scratch_babbling": "tab:green"}


def _series(stats, key):
    return np.array([np.nan if s[key] is None else s[key] for s in stats], dtype=float)


def plot_adapt(result: dict, path) -> None:
    """Three panels (success rate, path efficiency, prediction error on a log axis) to ``path`` (PNG)."""
    agg, config = result["aggregate"], result["config"]
    fig = new_figure((13, 3.8), layout="constrained")
    axes = fig.subplots(1, 3)
    last = max(max(c["steps"]) for c in agg.values())
    for condition, curve in agg.items():
        x = np.array(curve["steps"], dtype=float)
        for ax, key in zip(axes, ("success_rate", "path_efficiency", "prediction_error")):
            mean, lo, hi = (_series(curve[key], k) for k in ("mean", "min", "max"))
            if condition == "frozen":  # one evaluation: the same at every step
                x_, mean, lo, hi = np.array([0.0, last]), mean[[0, 0]], lo[[0, 0]], hi[[0, 0]]
            else:
                x_ = x
            ax.plot(x_, mean, color=_COLOURS[condition], label=_LABELS[condition],
                    linestyle="--" if condition == "frozen" else "-")
            ax.fill_between(x_, lo, hi, color=_COLOURS[condition], alpha=0.15, linewidth=0)
    axes[0].axhline(0.95, color="k", linewidth=0.6, linestyle=":")
    axes[0].set_ylim(-0.02, 1.02)
    axes[0].set_ylabel(f"success rate ({config['n_tests']} tests, border {config['test_border']:g})")
    axes[1].set_ylabel("path efficiency (successful tests)")
    axes[2].set_ylabel("prediction error (fresh babbling samples)")
    axes[2].set_yscale("log")
    for ax in axes:
        ax.set_xlabel("movement steps since the change")
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=7, loc="lower right")
    seeds = len(config["seeds"])
    fig.suptitle(f"{config['arm']} changed: {', '.join(config['changes'])} ({config['method']}, "
                 f"{seeds} seed{'s' if seeds > 1 else ''}, mean and min-max)", fontsize=10)
    save_figure(fig, path)
