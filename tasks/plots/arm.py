"""Still pictures of the arm and of what XCSF learned (matplotlib's Agg; no GL, no MuJoCo).

- ``figure7``: a Figure 7 style still of reaching trajectories;
- ``plot_conditions``: the population's conditions, projected onto pairs of posture dimensions;
- ``plot_jacobian_field``: learned against true local Jacobians as arrows over the workspace.

The arm's geometry comes in as arguments (joint positions, ranges), so nothing here imports the arm.
"""

from __future__ import annotations

import math

import numpy as np

from ._figure import new_figure, save_figure

__all__ = ["figure7", "plot_conditions", "projected_ellipses", "plot_jacobian_field"]

#: Goal counts as reached within this distance (tasks.reaching.SUCCESS_RADIUS).
SUCCESS_RADIUS = 0.05

def _workspace_outline(ax, reach=3.6):
    a = np.linspace(0, 2 * np.pi, 200)
    ax.plot(reach * np.cos(a), reach * np.sin(a), color="0.85", lw=0.8, zorder=0)
    ax.plot([0], [0], marker="s", color="0.3", ms=5, zorder=5)


def _group_by_goal(goals, tol=1e-6):
    keys, groups = [], []
    for i, g in enumerate(goals):
        for k, key in enumerate(keys):
            if np.linalg.norm(key - g) < tol:
                groups[k].append(i)
                break
        else:
            keys.append(g)
            groups.append([i])
    return keys, groups


def figure7(trajectories, goals, path_png, titles=None, posture_every: int | None = None,
            max_postures: int = 14, radius: float = SUCCESS_RADIUS, suptitle: str | None = None,
            panel_size: float = 4.2) -> None:
    """A Figure 7 style still (PNG): one panel per distinct goal; in it each trajectory's postures
    (every ``posture_every``-th, by default about ``max_postures`` per trajectory) as thin lines, the
    final posture thick, the hand path, the start hand (open circle) and the goal (green disc of the
    success radius and a cross).

    ``trajectories``: list of (T, 3) joint angles in degrees; ``goals``: one (2,) per trajectory.
    ``titles``: one per panel (in order of first appearance of each goal), or None.
    """
    trajs = [np.asarray(t, dtype=float) for t in trajectories]
    for t in trajs:
        if t.ndim != 3 or t.shape[2] != 2 or len(t) == 0 or not np.all(np.isfinite(t)):
            raise ValueError(f"each trajectory must be finite (T, joints + 1, 2) joint positions with T >= 1, "
                             f"got shape {t.shape}")
    goals = [np.asarray(g, dtype=float).reshape(2) for g in goals]
    if len(trajs) != len(goals) or not trajs:
        raise ValueError(f"need one goal per trajectory and at least one, got {len(trajs)} and {len(goals)}")
    keys, groups = _group_by_goal(goals)
    import matplotlib

    fig = new_figure((panel_size * len(keys), panel_size + 0.3))
    axes = fig.subplots(1, len(keys), squeeze=False)[0]
    cmap = matplotlib.colormaps["tab10"]
    extents = []
    for p, (goal, members) in enumerate(zip(keys, groups)):
        ax = axes[p]
        _workspace_outline(ax)
        pts_all = [np.array([[0.0, 0.0]]), goal[None]]
        for j, i in enumerate(members):
            t = trajs[i]
            colour = cmap(j % 10)
            every = posture_every or max(1, math.ceil((len(t) - 1) / max(1, max_postures)))
            idx = list(range(0, len(t) - 1, every))
            joints = t  # (T, 4, 2)
            for k in idx:
                ax.plot(joints[k, :, 0], joints[k, :, 1], color=colour, lw=0.6, alpha=0.45,
                        solid_capstyle="round", zorder=2)
            ax.plot(joints[-1, :, 0], joints[-1, :, 1], color=colour, lw=2.6, solid_capstyle="round",
                    marker="o", ms=3, zorder=4)
            ax.plot(joints[:, 3, 0], joints[:, 3, 1], color=colour, lw=1.0, ls="-", alpha=0.9, zorder=3)
            ax.plot(joints[0, 3, 0], joints[0, 3, 1], marker="o", mfc="white", mec=colour, ms=5, zorder=5)
            pts_all.append(joints.reshape(-1, 2))
        import matplotlib.patches as mpatches

        ax.add_patch(mpatches.Circle(goal, radius, color=(0.1, 0.75, 0.1), alpha=0.6, zorder=6))
        ax.plot(*goal, marker="+", color=(0.0, 0.45, 0.0), ms=14, mew=1.5, zorder=7)
        extents.append(np.concatenate(pts_all))
        ax.set_aspect("equal")
        ax.tick_params(labelsize=7)
        title = titles[p] if titles and p < len(titles) else (f"goal ({goal[0]:.2f}, {goal[1]:.2f}), "
                                                               f"{len(members)} trajectories")
        ax.set_title(title, fontsize=9)
    # one scale for all panels, so they compare
    allp = np.concatenate(extents)
    lo, hi = allp.min(0) - 0.25, allp.max(0) + 0.25
    c, half = (lo + hi) / 2, max(hi - lo) / 2
    for ax in axes:
        ax.set_xlim(c[0] - half, c[0] + half)
        ax.set_ylim(c[1] - half, c[1] + half)
    if suptitle:
        fig.suptitle(suptitle, fontsize=10)
        fig.tight_layout(rect=(0, 0, 1, 0.95))
    else:
        fig.tight_layout()
    save_figure(fig, path_png)


def _classifier_arrays(pop):
    if not isinstance(pop, dict):
        raise TypeError(f"classifiers must be a dict of arrays (XCSF.classifiers()), got {type(pop).__name__}")
    center = np.asarray(pop["center"], dtype=float)
    stretch = np.asarray(pop["stretch"], dtype=float)
    n, k = center.shape if center.ndim == 2 else (0, 0)
    if center.ndim != 2 or stretch.shape != center.shape:
        raise ValueError(f"center and stretch must be (n, k) arrays, got {center.shape} and {stretch.shape}")
    rot = pop.get("rotation")
    rot = np.broadcast_to(np.eye(k), (n, k, k)) if rot is None else np.asarray(rot, dtype=float).reshape(n, k, k)
    num = np.asarray(pop.get("numerosity", np.ones(n)), dtype=float).reshape(n)
    return center, stretch, rot, num


def projected_ellipses(center, stretch, rotation, pair, scale: float = 0.2):
    """2-D shadows of ellipsoids {c + R diag(s) z : |z| <= 1} on dimensions ``pair``: (centres (n,2),
    widths (n,), heights (n,), angles in degrees (n,)), full axis lengths already times ``scale``.

    The shadow of an ellipsoid with axes A = R diag(s) on the rows P of ``pair`` is the ellipse with
    shape matrix P A A^T P^T (its semi-axes: square roots of that matrix's eigenvalues)."""
    pair = list(pair)
    A = rotation * stretch[:, None, :]  # columns of R scaled by s
    PA = A[:, pair, :]  # (n, 2, k)
    cov = PA @ np.swapaxes(PA, 1, 2)  # (n, 2, 2)
    evals, evecs = np.linalg.eigh(cov)  # ascending
    semi = np.sqrt(np.clip(evals, 0, None)) * scale
    major = evecs[:, :, 1]
    angles = np.degrees(np.arctan2(major[:, 1], major[:, 0]))
    return center[:, pair], 2 * semi[:, 1], 2 * semi[:, 0], angles


def plot_conditions(classifiers, path_png, pairs=((0, 1), (0, 2), (1, 2)), scale: float = 0.2,
                    title: str | None = None, titles=None, labels=("shoulder", "elbow", "wrist"),
                    ranges_deg=((-60, 150), (0, 150), (-10, 150)), panel_size: float = 3.6) -> None:
    """The population's conditions as ellipses: each ellipsoid projected (its shadow) onto each pair of
    posture dimensions, at ``scale`` (0.2 = the paper's 20%) of its size, in normalised posture space
    ([0, 1] per joint; ticks also in degrees). Line darkness grows with numerosity.

    ``classifiers``: one population (a dict with 'center' (n,k), 'stretch' (n,k), optional 'rotation'
    (n,k,k) whose columns are the axes, optional 'numerosity' (n,); ``XCSF.classifiers()`` gives this)
    or a list of them (e.g. before and after compaction): one row of panels each; ``titles`` per row.
    """
    pops = [classifiers] if isinstance(classifiers, dict) else list(classifiers)
    if not pops:
        raise ValueError("plot_conditions needs at least one population")
    from matplotlib.collections import EllipseCollection

    fig = new_figure((panel_size * len(pairs), (panel_size + 0.3) * len(pops) + 0.4), layout="constrained")
    subfigs = fig.subfigures(len(pops), 1, squeeze=False)[:, 0]
    for r, pop in enumerate(pops):
        center, stretch, rot, num = _classifier_arrays(pop)
        order = np.argsort(num)  # the most numerous drawn last, on top
        n = len(num)
        base = min(0.9, 25 / math.sqrt(max(n, 1)))  # thousands of outlines: fainter lines
        colours = np.zeros((n, 4))
        colours[:, :3] = (0.1, 0.25, 0.6)
        if n:
            colours[:, 3] = base * (0.35 + 0.65 * np.log1p(num) / max(np.log1p(num.max()), 1e-9))
        axes = subfigs[r].subplots(1, len(pairs), squeeze=False)[0]
        for c, pair in enumerate(pairs):
            ax = axes[c]
            if n:
                xy, w, h, ang = projected_ellipses(center[order], stretch[order], rot[order], pair, scale)
                ax.add_collection(EllipseCollection(w, h, ang, units="xy", offsets=xy,
                                                    offset_transform=ax.transData, facecolors="none",
                                                    edgecolors=colours[order], linewidths=0.5))
            ax.set_xlim(0, 1)
            ax.set_ylim(0, 1)
            ax.set_aspect("equal")
            for axis, dim, setter in ((ax.xaxis, pair[0], ax.set_xlabel), (ax.yaxis, pair[1], ax.set_ylabel)):
                lo, hi = ranges_deg[dim]
                axis.set_ticks([0, 0.5, 1])
                axis.set_ticklabels([f"{lo:g}°", f"{(lo + hi) / 2:g}°", f"{hi:g}°"], fontsize=7)
                setter(labels[dim], fontsize=8)
        row_title = titles[r] if titles and r < len(titles) else None
        subfigs[r].suptitle((row_title + ": " if row_title else "") + f"{n} classifiers ({int(num.sum())} micro)",
                            fontsize=9)
    fig.suptitle(title or f"conditions projected onto joint pairs ({scale:.0%} of their size)", fontsize=10)
    save_figure(fig, path_png)


def plot_jacobian_field(hands, learned, true, path_png, wrist_deg: float, arrow_deg: float = 10.0,
                        compare_true: bool = True, title: str | None = None, panel_size: float = 5.0,
                        joint_names=("shoulder", "elbow", "wrist")) -> None:
    """Local Jacobians as arrows over the workspace (PNG).

    At each hand position ``hands`` (n, 2), one arrow per joint (three colours): the hand displacement
    for ``arrow_deg`` degrees of that joint, from ``learned`` (n, 2, 3) Jacobians per radian (NaN rows:
    no local model there). With ``compare_true`` a second panel shows ``true`` (n, 2, 3) the same way,
    and the title gives the mean relative column error. ``tasks.forward_model.jacobian_field`` makes
    the three arrays for a model.
    """
    hands, learned, true = (np.asarray(a, dtype=float) for a in (hands, learned, true))
    wrist = float(wrist_deg)
    panels = [("learned", learned)] + ([("true", true)] if compare_true else [])
    colours = [(0.85, 0.2, 0.15), (0.15, 0.45, 0.85), (0.2, 0.65, 0.2)]
    fig = new_figure((panel_size * len(panels), panel_size + 0.4))
    axes = fig.subplots(1, len(panels), squeeze=False)[0]
    step = math.radians(arrow_deg)
    for ax, (name, J) in zip(axes, panels):
        _workspace_outline(ax)
        ax.scatter(hands[:, 0], hands[:, 1], s=4, color="0.4", zorder=3)
        for j, jn in enumerate(joint_names):
            d = J[:, :, j] * step
            ok = np.all(np.isfinite(d), axis=1)
            ax.quiver(hands[ok, 0], hands[ok, 1], d[ok, 0], d[ok, 1], angles="xy", scale_units="xy", scale=1,
                      color=colours[j], width=0.004, headwidth=3.5, headlength=4, zorder=4,
                      label=f"{jn} +{arrow_deg:g}°")
        ax.set_aspect("equal")
        ax.set_xlim(-3.9, 3.9)
        ax.set_ylim(-3.9, 3.9)
        ax.tick_params(labelsize=7)
        ax.set_title(f"{name} Jacobian (wrist at {wrist:g}°)", fontsize=9)
        ax.legend(loc="lower left", fontsize=7, framealpha=0.8)
    ok = np.all(np.isfinite(learned), axis=(1, 2))
    err = np.linalg.norm(learned[ok] - true[ok], axis=1) / np.maximum(np.linalg.norm(true[ok], axis=1), 1e-12)
    summary = f"mean relative column error {np.mean(err):.3f}" if ok.any() else "no local models"
    fig.suptitle(title or f"hand displacement for {arrow_deg:g}° of each joint; {summary}", fontsize=10)
    fig.tight_layout()
    save_figure(fig, path_png)


