"""The report's figures, drawn with matplotlib's object API on the Agg canvas (no display, no
global backend switch): the measures' bar charts, the sampled-back success bars, and one model
figure per object and algorithm.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from graspaff.algorithms import ALGORITHMS
from graspaff.exceptions import InputError
from graspaff.pipeline.records import ResultsRecord
from graspaff.pipeline.report.analysis import MEASURES
from graspaff.rotations import quat_to_matrix

#: One colour per algorithm (bar charts) or component (model figures).
_COLOURS = ("tab:blue", "tab:orange", "tab:green", "tab:red", "tab:purple", "tab:brown",
            "tab:pink", "tab:gray", "tab:olive", "tab:cyan")


def _canvas_figure(**kw: Any):
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(**kw)
    FigureCanvasAgg(fig)
    return fig


def plot_metrics(stats: dict, path: Path) -> Path:
    """Bar charts of TPR, PRC, ARI and test CLL per object, every algorithm, std error bars."""
    objs = list(stats)
    algs = [a for a in ALGORITHMS if a in stats[objs[0]][MEASURES[0][0]]]
    width = 0.76 / len(algs)
    fig = _canvas_figure(figsize=(5 + 0.8 * len(algs) * len(objs), 3.6), layout="constrained")
    axes = fig.subplots(1, 4)
    x = np.arange(len(objs))
    for ax, (field, label, _) in zip(axes, MEASURES[:4]):
        for i, alg in enumerate(algs):
            means = [stats[o][field][alg]["mean"] for o in objs]
            stds = [stats[o][field][alg]["std"] for o in objs]
            ax.bar(x + (i - (len(algs) - 1) / 2) * width, means, width, yerr=stds, capsize=3, label=f"{alg} offset",
                   color=_COLOURS[i])
        ax.set_xticks(x, objs, rotation=20)
        ax.set_title(label)
        if field in ("tpr", "prc"):
            ax.set_ylim(0, 1.05)
    axes[0].legend(fontsize=8)
    fig.savefig(path, dpi=110)
    return path


def plot_physics(rows: dict[str, dict[str, dict]], path: Path) -> Path:
    """Bars of sampled-back success per object: ceiling, both models (pooled), floor; Wilson 95% bars.

    ``rows[object][label] = {"success": float | None, "ci": (low, high)}``.
    """
    objs = list(rows)
    models = [f"{a} offset" for a in ALGORITHMS if any(f"{a} offset" in r for r in rows.values())]
    labels = ("ceiling (auto)", *models, "floor (random)")
    colours = ("tab:olive", *_COLOURS[: len(models)], "tab:gray")
    fig = _canvas_figure(figsize=(3 + 0.45 * len(labels) * len(objs), 3.4), layout="constrained")
    ax = fig.add_subplot()
    x = np.arange(len(objs))
    width = 0.8 / len(labels)
    for i, (label, colour) in enumerate(zip(labels, colours)):
        vals, err = [], [[], []]
        for o in objs:
            e = rows[o].get(label) or {}
            v = e.get("success")
            ci = e.get("ci") or (None, None)
            ok = v is not None and ci[0] is not None and math.isfinite(ci[0])
            vals.append(v if v is not None else 0.0)
            err[0].append(v - ci[0] if ok else 0.0)
            err[1].append(ci[1] - v if ok else 0.0)
        ax.bar(x + (i - (len(labels) - 1) / 2) * width, vals, width, yerr=err, capsize=2, label=label, color=colour)
    ax.set_xticks(x, objs)
    ax.set_ylim(0, 1.05)
    ax.set_ylabel("grasp success")
    ax.legend(fontsize=7, ncols=2)
    fig.savefig(path, dpi=110)
    return path


def _ellipsoid(mean: np.ndarray, cov: np.ndarray, scale: float = 2.0, n: int = 16):
    vals, vecs = np.linalg.eigh(cov)
    radii = scale * np.sqrt(np.clip(vals, 0.0, None))
    u, v = np.meshgrid(np.linspace(0, 2 * np.pi, n), np.linspace(0, np.pi, n // 2 + 1))
    sphere = np.stack([np.cos(u) * np.sin(v), np.sin(u) * np.sin(v), np.cos(v)], axis=-1)
    pts = mean + (sphere * radii) @ vecs.T
    return pts[..., 0], pts[..., 1], pts[..., 2]


def girdle_ring(mean: np.ndarray, axis: np.ndarray, hand_positions: np.ndarray, n: int = 64) -> np.ndarray:
    """Points ``(n, 3)`` of a girdle component's ring of hand positions: the circle about the
    component's axis through its centroid ``mean`` whose radius is the hand positions' mean
    distance from that axis (the ring the original study drew)."""
    a = np.asarray(axis, dtype=float) / np.linalg.norm(axis)
    d = np.asarray(hand_positions, dtype=float) - mean
    radial = d - np.outer(d @ a, a)
    radius = float(np.linalg.norm(radial, axis=1).mean()) if len(d) else 0.0
    height = float((d @ a).mean()) if len(d) else 0.0
    u = np.cross(a, [1.0, 0.0, 0.0] if abs(a[0]) < 0.9 else [0.0, 1.0, 0.0])
    u /= np.linalg.norm(u)
    v = np.cross(a, u)
    t = np.linspace(0.0, 2.0 * np.pi, n)
    return mean + height * a + radius * (np.outer(np.cos(t), u) + np.outer(np.sin(t), v))


def _ellipse(mean: np.ndarray, cov: np.ndarray, scale: float = 2.0, n: int = 48) -> np.ndarray:
    vals, vecs = np.linalg.eigh(cov)
    t = np.linspace(0.0, 2.0 * np.pi, n)
    circle = np.stack([np.cos(t), np.sin(t)], axis=1) * scale * np.sqrt(np.clip(vals, 0.0, None))
    return mean + circle @ vecs.T


#: The 2-D views of :func:`plot_model`: (title, object-frame axes shown horizontally, vertically).
VIEWS = (("top view (down the object's z)", 0, 1), ("side view (along the object's y)", 0, 2))


def plot_model(model, obj_p_hand: np.ndarray, obj_q_hand: np.ndarray, path: Path, title: str) -> Path:
    """Hand positions, their offsets to the centroid Gaussians and the girdle rings of one model
    (object frame): a 3-D view, and the top and side views of the original study's figures."""
    labels = np.asarray(model.predict(obj_p_hand, obj_q_hand))
    fig = _canvas_figure(figsize=(13.5, 4.8), layout="constrained")
    ax3 = fig.add_subplot(1, 3, 1, projection="3d")
    flat = [fig.add_subplot(1, 3, k) for k in (2, 3)]
    for j, kind in enumerate(model.kinds_):
        c = _COLOURS[j % len(_COLOURS)]
        sel = labels == j
        pts = obj_p_hand[sel]
        mu = np.asarray(model.means_[j])
        cov = np.asarray(model.covariances_[j])
        # offsets: from a few hand positions x_i to their reference points x_i + R_i s_j
        pick = np.flatnonzero(sel)[:: max(1, int(sel.sum()) // 12)][:12]
        refs = obj_p_hand[pick] + (quat_to_matrix(obj_q_hand[pick]) @ np.asarray(model.offsets_[j]) if pick.size else 0.0)
        ring = girdle_ring(mu, model.orientations_[j].obj_axis, pts) if kind == "girdle" and len(pts) else None
        label = f"{j}: {kind} w={float(model.weights_[j]):.2f}"
        if len(pts):
            ax3.scatter(pts[:, 0], pts[:, 1], pts[:, 2], s=6, color=c, alpha=0.5)
        for x, y in zip(obj_p_hand[pick], refs):
            ax3.plot(*np.stack([x, y]).T, color=c, lw=0.8, alpha=0.8)
        ax3.plot_wireframe(*_ellipsoid(mu, cov), color=c, lw=0.5, alpha=0.8)
        ax3.scatter(*mu, color=c, s=40, marker="x", label=label)
        if ring is not None:
            ax3.plot(*ring.T, color=c, lw=1.2, ls="--")
        for ax, (_, h, v) in zip(flat, VIEWS):
            if len(pts):
                ax.scatter(pts[:, h], pts[:, v], s=4, color=c, alpha=0.4)
            for x, y in zip(obj_p_hand[pick], refs):
                ax.plot([x[h], y[h]], [x[v], y[v]], color=c, lw=0.8, alpha=0.8)
            ax.plot(*_ellipse(mu[[h, v]], cov[np.ix_([h, v], [h, v])]).T, color=c, lw=1.0)
            ax.scatter(mu[h], mu[v], color=c, s=40, marker="x")
            if ring is not None:
                ax.plot(ring[:, h], ring[:, v], color=c, lw=1.2, ls="--")
    extent = np.vstack([obj_p_hand, np.asarray(model.means_)])
    lo, hi = extent.min(axis=0), extent.max(axis=0)
    mid, half = (lo + hi) / 2, max((hi - lo).max() / 2, 1e-3) * 1.05
    ax3.set_xlim(mid[0] - half, mid[0] + half)
    ax3.set_ylim(mid[1] - half, mid[1] + half)
    ax3.set_zlim(mid[2] - half, mid[2] + half)
    ax3.set_xlabel("x [m]")
    ax3.set_ylabel("y [m]")
    ax3.set_zlabel("z [m]")
    ax3.legend(fontsize=7, loc="upper left")
    names = "xyz"
    for ax, (view, h, v) in zip(flat, VIEWS):
        ax.set_xlim(mid[h] - half, mid[h] + half)
        ax.set_ylim(mid[v] - half, mid[v] + half)
        ax.set_aspect("equal")
        ax.locator_params(nbins=5)
        ax.set_xlabel(f"{names[h]} [m]")
        ax.set_ylabel(f"{names[v]} [m]")
        ax.set_title(view, fontsize=8)
    fig.suptitle(f"{title}: hand positions, offsets to the centroid Gaussians (2 sd), girdle rings (dashed)",
                 fontsize=9)
    fig.savefig(path, dpi=100)
    return path


def figure_inputs(results_dir: Path, rec: ResultsRecord) -> tuple[Any, np.ndarray, np.ndarray] | str:
    """The model of ``rec`` and its training draw (both validated), or why there is no figure."""
    from graspaff.demonstrations import Demonstrations
    from graspaff.mixture import AffordanceMixture
    from graspaff.pipeline.layout import demonstrations_path
    from graspaff.pipeline.seeds import draw_indices

    model_file = results_dir / rec.model_path
    demos_file = demonstrations_path(results_dir, rec.object)
    if not model_file.exists() or not demos_file.exists():
        return f"model or demonstrations file missing ({model_file.name})"
    model = AffordanceMixture.load(model_file, object_name=rec.object)
    demos = Demonstrations.load(demos_file)
    if demos.object_name != rec.object:
        raise InputError(f"holds demonstrations of {demos.object_name!r}, not {rec.object!r}",
                         path=demos_file, field="object_name")
    draw = rec.params["draw"]
    if not all(isinstance(d, int) and d >= 1 for d in draw) or sum(draw) > len(demos):
        raise InputError(f"draw {draw} does not fit the {len(demos)} demonstrations of {demos_file}",
                         field=f"{results_dir / 'results.jsonl'} ({rec.object}, run {rec.run}): params")
    idx = draw_indices(len(demos), draw, rec.stage_seeds["draw"])["train"]
    return model, demos.obj_p_hand[idx], demos.obj_q_hand[idx]
