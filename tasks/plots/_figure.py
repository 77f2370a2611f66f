"""A matplotlib figure without pyplot's global state, and its atomic save."""
from __future__ import annotations

from xcsf._files import atomic_path

__all__ = ["new_figure", "save_figure"]


def new_figure(figsize, dpi: int = 110, layout=None):
    """A Figure on the Agg canvas (no GUI backend, no pyplot figure list to leak into)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=figsize, dpi=dpi, layout=layout)
    FigureCanvasAgg(fig)
    return fig


def save_figure(fig, path, **savefig_kwargs) -> None:
    """Saves ``fig`` as PNG at ``path`` atomically (default: tight box, white background)."""
    kwargs = {"bbox_inches": "tight", "facecolor": "white", **savefig_kwargs}
    with atomic_path(path, ".png") as tmp:
        fig.savefig(tmp, format="png", **kwargs)
