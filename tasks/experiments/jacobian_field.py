"""The learned and the true local Jacobians of the paper's arm over a grid of postures: what
``xcsf-arm jacobians`` draws (``tasks.plots.arm.plot_jacobian_field``)."""
from __future__ import annotations

from pathlib import Path
from typing import Callable

import numpy as np

from tasks import paper_arm
from tasks.learned.forward import ArmForwardModel
from tasks.learned.record import PAPER_ARM
from tasks.postures import shrink_ranges

__all__ = ["jacobian_field", "check_paper_model"]


def check_paper_model(model: ArmForwardModel) -> None:
    """ValueError unless ``model`` is a forward model of the paper's arm (the grid is shoulder x elbow)."""
    if not isinstance(model, ArmForwardModel):
        raise TypeError(f"the Jacobian field draws a learned forward model, got {type(model).__name__}")
    record = model.arm_record
    if record["file"] != PAPER_ARM["file"] or len(record["joint_names"]) != 3:
        raise ValueError(f"the Jacobian field draws the paper's arm (shoulder x elbow grid); the model is of "
                         f"{Path(record['file']).name}")


def jacobian_field(jacobians: Callable, n: int = 7, wrist_deg: float | None = None,
                   border: float = 0.1) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    """The learned and the true local Jacobians over an n x n grid of shoulder x elbow postures inside
    the ranges shrunk by ``border``, the wrist at ``wrist_deg`` (default: the centre of its range), for
    ``tasks.plots.arm.plot_jacobian_field``: (hands (n*n, 2), learned (n*n, 2, 3), true (n*n, 2, 3),
    wrist_deg). ``jacobians``: a forward model of the paper's arm's match set at a posture (its
    ``jacobians`` method: J (M, 2, 3), numerosity, fitness). Learned: the match set's
    fitness-weighted mean (what XCSF's system prediction uses), NaN where no classifier matches;
    true: the analytic Jacobian. Both per radian."""
    border = float(border)
    if not 0.0 <= border < 0.5:
        raise ValueError(f"border must be a fraction in [0, 0.5), got {border:g}")
    lo, hi = shrink_ranges(border, paper_arm.JOINT_RANGES_DEG).T
    wrist = float(np.mean(paper_arm.JOINT_RANGES_DEG[2])) if wrist_deg is None else float(wrist_deg)
    sh, el = np.meshgrid(np.linspace(lo[0], hi[0], n), np.linspace(lo[1], hi[1], n), indexing="ij")
    postures = np.stack([sh.ravel(), el.ravel(), np.full(sh.size, wrist)], axis=1)
    learned = np.empty((len(postures), 2, 3))
    for i, p in enumerate(postures):
        J, _num, fit = (np.asarray(x, dtype=float) for x in jacobians(p))
        if len(J) == 0:
            learned[i] = np.nan
            continue
        w = fit if np.sum(fit) > 0 else np.ones(len(J))
        learned[i] = np.einsum("m,mij->ij", w / w.sum(), J)
    return paper_arm.joint_positions(postures)[:, 3], learned, paper_arm.analytic_jacobian(postures), wrist
