"""The learning curves of ``xcsf-experiments continuous-curves``: pinv controlling the paper's arm in
the continuous plant, its model trained kinematically or in the continuous plant; success rate,
path efficiency and time to the goal against the training iterations (mean over the runs, min to
max shaded). Takes what ``tasks.experiments.continuous_runs.learning_curves`` returns."""
from __future__ import annotations

import numpy as np

from ._figure import new_figure, save_figure

__all__ = ["plot_continuous_curves"]

_LABELS = {"kinematic": "trained kinematically (the paper's babbling)",
           "continuous": "trained in the continuous plant (babbling in time)"}
_COLOURS = {"kinematic": "tab:blue", "continuous": "tab:orange"}


def plot_continuous_curves(result: dict, path) -> None:
    """Three panels to ``path`` (PNG)."""
    config = result["config"]
    fig = new_figure((13, 3.8), layout="constrained")
    axes = fig.subplots(1, 3)
    for condition, agg in result["aggregate"].items():
        x = np.array(agg["iteration"], dtype=float)
        for ax, key in zip(axes, ("success_rate", "path_efficiency", "time_to_goal_s")):
            mean, lo, hi = (np.array([np.nan if s[k] is None else s[k] for s in agg[key]], dtype=float)
                            for k in ("mean", "min", "max"))
            ax.plot(x, mean, color=_COLOURS[condition], label=_LABELS[condition])
            ax.fill_between(x, lo, hi, color=_COLOURS[condition], alpha=0.15, linewidth=0)
    axes[0].axhline(0.95, color="k", linewidth=0.6, linestyle=":")
    axes[0].set_ylim(-0.02, 1.02)
    axes[0].set_ylabel(f"success rate (78 tests, border {config['test_border']:g})")
    axes[1].set_ylabel("path efficiency (successful tests)")
    axes[2].set_ylabel("time to the goal, s (successful tests)")
    for ax in axes:
        ax.set_xlabel("training iterations")
        ax.xaxis.set_major_formatter(lambda v, _: f"{v / 1000:g}k")
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=7, loc="lower right")
    fig.suptitle(f"pinv in the continuous plant at {config['control_rate_hz']:g} Hz, {config['runs']} runs "
                 f"(mean, min-max)", fontsize=10)
    save_figure(fig, path)
