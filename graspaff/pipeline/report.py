"""Markdown report with PNG figures of an experiment folder (``graspaff report DIR --out R``).

Contents (``R/report.md``, figures beside it):

* parameters, code version(s), library versions (mujoco, numpy, scipy) and run time;
* the matching rule of the results (:mod:`graspaff.metrics`);
* TPR, PRC, ARI, test CLL (and the physically judged TPR/PRC) per object and algorithm: mean,
  standard deviation, two-sample t-test (:func:`graspaff.metrics.compare_algorithms`), bar chart
  ``metrics.png`` with standard-deviation error bars. The physical judgement is made here, from
  each record's per-component sampled-back counts and the object's per-type ceiling
  (``baselines/<object>.json``), because the runs that write the records run in parallel with
  the ceiling's trials (:func:`judge_record`);
* how often each combination (n_watson, n_girdle) was chosen;
* the physics table and bar chart ``physics.png``: ceiling (teacher postures closed with "auto";
  own synergy beside it), the models' sampled-back success, floor (random postures), with
  Wilson 95% intervals; teacher success per grasp type; failure reasons;
* for one representative run per object and algorithm (the run whose test CLL is closest to
  the median): per-component details and success, and ``model_<object>_<algorithm>.png`` —
  hand positions of the training draw as point clouds coloured by component, the grasp-centroid
  Gaussians as 2-sigma ellipsoids, offsets drawn from a dozen hand positions of each cloud to
  their grasp reference points ``x_i + R_i s_j`` (which gather at the centroid mean), and girdle
  components' rotation axes (object frame) through their centroid means.

Figures use matplotlib's object API with the Agg canvas (no display, no global backend switch).
"""

from __future__ import annotations

import math
import os
import shlex
import time
from collections import Counter, defaultdict
from pathlib import Path
from typing import Any, Iterable

import numpy as np

from graspaff.algorithms import ALGORITHMS, BASELINES
from graspaff.exceptions import InputError
from graspaff.metrics import (
    CEILING_FRACTION,
    MIN_COVERAGE,
    MIN_PURITY,
    MatchResult,
    compare_algorithms,
    judge_physically,
    summarize,
    wilson_interval,
)
from graspaff.results import (
    atomic_write_text,
    check_output_dir,
    check_record,
    format_versions,
    read_json,
    read_jsonl,
)
from graspaff.rotations import quat_to_matrix

#: (record field, label, format) of the learning measures.
MEASURES = (
    ("tpr", "TPR", ".3f"),
    ("prc", "PRC", ".3f"),
    ("ari", "ARI", ".3f"),
    ("test_cll", "test CLL", ".1f"),
    ("physical_tpr", "TPR (physical)", ".3f"),
    ("physical_prc", "PRC (physical)", ".3f"),
    ("sim_success", "sim success", ".3f"),
    ("n_components", "components", ".2f"),
)

#: What each matching rule of :data:`graspaff.metrics.MATCHING_RULES` means, for the report.
RULE_TEXT = {
    "purity": (
        f"a component is a candidate for a grasp type when at least {float(MIN_PURITY):.0%} of its test "
        f"samples are of that type; the type's true positive is its candidate holding the most of the "
        f"type's test samples, if that is at least {MIN_COVERAGE} of them (a smaller one is a "
        f"`fragment`); physical: a true positive is a false positive (`sim_fail`) when the upper end "
        f"of the Wilson 95% interval of its sampled-back success is below {CEILING_FRACTION:g} × the "
        f"ceiling (auto) of its type"
    ),
    "majority": (
        "the literal rule first implemented: a component is a candidate for the grasp type holding "
        "more than half of its test samples; the type's true positive is its candidate holding the "
        "most of the type's samples, however few; physical: a true positive is a false positive "
        "(`sim_fail`) when fewer than half of its sampled-back postures succeed"
    ),
}

_COLOURS = ("tab:blue", "tab:orange", "tab:green", "tab:red", "tab:purple", "tab:brown",
            "tab:pink", "tab:gray", "tab:olive", "tab:cyan")


def fmt(value: float | None, spec: str) -> str:
    """Format a number; ``None``/nan as an em dash (infinities print as ``inf``)."""
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return "—"
    return format(value, spec)


def fmt_p(p: float | None) -> str:
    """p-value: 4 decimals, scientific below 1e-4."""
    if p is None or not math.isfinite(p):
        return "—"
    return f"{p:.4f}" if p >= 1e-4 else f"{p:.1e}"


def fmt_ci(ci) -> str:
    """``[low, high]`` with 3 decimals; missing or nan as an em dash."""
    if not ci or ci[0] is None or not math.isfinite(ci[0]):
        return "—"
    return f"[{ci[0]:.3f}, {ci[1]:.3f}]"


def ordered_objects(records: Iterable[dict]) -> list[str]:
    """Objects in first-seen order."""
    seen: dict[str, None] = {}
    for r in records:
        seen.setdefault(r["object"], None)
    return list(seen)


def algorithms_in(records: Iterable[dict]) -> list[str]:
    """The algorithms of ``records``, in :data:`graspaff.algorithms.ALGORITHMS` order."""
    present = {r["algorithm"] for r in records}
    return [a for a in ALGORITHMS if a in present]


def baselines_of(measure: dict) -> list[str]:
    """The baselines ``learned`` was t-tested against in one ``aggregate`` entry."""
    return list(measure["ttest"])


def aggregate(records: list[dict]) -> dict[str, dict[str, Any]]:
    """Per object and measure: summary of every algorithm and the t-tests of ``learned``
    against each baseline present.

    Returns ``{object: {field: {algorithm: summary, ..., "ttest": {baseline: {...}}}}}``.
    """
    algs = algorithms_in(records)
    by = defaultdict(lambda: defaultdict(list))
    for r in records:
        by[(r["object"], r["algorithm"])]["_"].append(r)
    out: dict[str, dict[str, Any]] = {}
    for obj in ordered_objects(records):
        out[obj] = {}
        for field, _, _ in MEASURES:
            vals = {a: [r.get(field) for r in by[(obj, a)]["_"]] for a in algs}
            tests = {b: compare_algorithms(vals["learned"], vals[b]) for b in BASELINES if b in algs and "learned" in algs}
            out[obj][field] = {**{a: summarize(vals[a]) for a in algs}, "ttest": tests}
    return out


def representative(records: list[dict], obj: str, alg: str) -> dict | None:
    """The run of ``(obj, alg)`` whose test CLL is closest to the median (lowest run on ties)."""
    rs = sorted((r for r in records if r["object"] == obj and r["algorithm"] == alg), key=lambda r: r["run"])
    rs = [r for r in rs if r.get("test_cll") is not None]
    if not rs:
        return None
    med = float(np.median([r["test_cll"] for r in rs]))
    return min(rs, key=lambda r: (abs(r["test_cll"] - med), r["run"]))


def type_ceilings(baseline: dict | None) -> list[float | None] | None:
    """Success of each grasp type's teacher postures closed with "auto" (``None``: no split baseline)."""
    if not baseline or "per_group" not in baseline["ceiling_auto"]:
        return None
    return [g["success"] for g in baseline["ceiling_auto"]["per_group"]]


def matching_rule(record: dict) -> str:
    """The matching rule of a record (:meth:`graspaff.metrics.MatchResult.from_dict`'s reading)."""
    return MatchResult.from_dict(record["match"]).rule


def judge_record(record: dict, baseline: dict | None) -> dict:
    """``record`` with its physical judgement made against the object's per-type ceiling.

    A record without sampled-back postures is returned as it is. Otherwise a copy, with
    ``physical_tpr``, ``physical_prc`` and the components' ``physical_status`` of
    :func:`graspaff.metrics.judge_physically` (unjudged, ``None``, when the rule needs a ceiling
    and ``baseline`` has none split by grasp type).
    """
    if not record.get("sim_n"):
        return record
    match = judge_physically(MatchResult.from_dict(record["match"]), type_ceilings(baseline))
    return {**record, "match": match.to_dict(), "physical_tpr": match.physical_tpr,
            "physical_prc": match.physical_prc}


def pooled_success(records: list[dict]) -> dict[str, Any]:
    """Sampled-back success pooled over runs, with its Wilson interval."""
    n = sum(int(r.get("sim_n") or 0) for r in records if r.get("sim_success") is not None)
    k = sum(round(r["sim_success"] * r["sim_n"]) for r in records if r.get("sim_success") is not None)
    return {"n": n, "successes": k, "success": k / n if n else None, "ci": wilson_interval(k, n)}


# --------------------------------------------------------------------------- figures


def _canvas_figure(**kw):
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


def _figure_inputs(results_dir: Path, rec: dict) -> tuple[Any, np.ndarray, np.ndarray] | str:
    """The model of ``rec`` and its training draw (both validated), or why there is no figure."""
    from graspaff.demonstrations import Demonstrations
    from graspaff.mixture import AffordanceMixture
    from graspaff.pipeline.layout import demonstrations_path
    from graspaff.pipeline.seeds import draw_indices

    model_file = results_dir / rec["model_path"]
    demos_file = demonstrations_path(results_dir, rec["object"])
    if not model_file.exists() or not demos_file.exists():
        return f"model or demonstrations file missing ({model_file.name})"
    model = AffordanceMixture.load(model_file, object_name=rec["object"])
    demos = Demonstrations.load(demos_file)
    if demos.object_name != rec["object"]:
        raise InputError(f"holds demonstrations of {demos.object_name!r}, not {rec['object']!r}",
                         path=demos_file, field="object_name")
    draw = rec["params"]["draw"]
    if not all(isinstance(d, int) and d >= 1 for d in draw) or sum(draw) > len(demos):
        raise InputError(f"draw {draw} does not fit the {len(demos)} demonstrations of {demos_file}",
                         field=f"{results_dir / 'results.jsonl'} ({rec['object']}, run {rec['run']}): params")
    idx = draw_indices(len(demos), draw, rec["stage_seeds"]["draw"])["train"]
    return model, demos.obj_p_hand[idx], demos.obj_q_hand[idx]


# --------------------------------------------------------------------------- the report


def _classes(counts: dict | None) -> str:
    """How a component's successful postures closed (``GraspResults.contact_class`` counts),
    so a component of a precision type that closes as wraps shows it."""
    if not counts:
        return "—"
    return ", ".join(f"{k} {v}" for k, v in counts.items() if v) or "—"


def _md_table(header: list[str], rows: list[list[str]]) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + "|".join(" --- " for _ in header) + "|"]
    lines += ["| " + " | ".join(row) + " |" for row in rows]
    return "\n".join(lines)


def _check_summary(s: Any, part: str, path: Path, group: bool = False) -> None:
    """One success summary of a baseline file: ``success``, ``ci``, ``reasons`` (not in a group),
    ``per_group`` (each a summary of ``n`` postures)."""
    if group and not (isinstance(s, dict) and isinstance(s.get("n"), int)):
        raise InputError("must be a summary of 'n' postures with 'success' and 'ci'", path=path, field=part)
    if not isinstance(s, dict) or not (group or isinstance(s.get("reasons"), dict)):
        raise InputError("must be a summary with 'success', 'ci' and 'reasons'", path=path, field=part)
    if not (s.get("success") is None or (isinstance(s["success"], (int, float)) and 0 <= s["success"] <= 1)):
        raise InputError(f"success must be in [0, 1] or null, got {s.get('success')!r}", path=path, field=part)
    if not isinstance(s.get("ci"), list) or len(s["ci"]) != 2:
        raise InputError(f"ci must be [low, high], got {s.get('ci')!r}", path=path, field=part)
    if "per_group" in s:
        if not isinstance(s["per_group"], list):
            raise InputError("per_group must be a list", path=path, field=part)
        for i, g in enumerate(s["per_group"]):
            _check_summary(g, f"{part}.per_group[{i}]", path, group=True)


def read_baselines(results_dir: str | os.PathLike) -> dict[str, dict]:
    """The cached baselines of an experiment folder (``baselines/<object>.json``), each validated.

    Raises
    ------
    InputError
        When a baseline file is malformed, naming the file and the field.
    """
    out = {}
    folder = Path(results_dir) / "baselines"
    if folder.is_dir():
        for p in sorted(folder.glob("*.json")):
            b = read_json(p)
            if not isinstance(b, dict) or not isinstance(b.get("object"), str):
                raise InputError("must be a dictionary naming its object", path=p, field="object")
            for part in ("ceiling_auto", "ceiling_own", "floor"):
                _check_summary(b.get(part), part, p)
            if "per_group" in b["ceiling_auto"] and not isinstance(b.get("grasp_names"), list):
                raise InputError("must list the grasp types of ceiling_auto.per_group", path=p, field="grasp_names")
            out[b["object"]] = b
    return out


def _check_report_record(rec: dict) -> None:
    """The fields a report reads from a results line, beyond :func:`check_record`'s."""
    check_record(rec)
    timing = rec.get("timing")
    if not isinstance(timing, dict) or not all(
        isinstance(timing.get(k), (int, float)) for k in ("select_s", "sim_s", "total_s")
    ):
        raise InputError("must hold select_s, sim_s and total_s in seconds", field="timing")
    match = rec.get("match")
    m = rec["n_watson"] + rec["n_girdle"]
    try:
        components = MatchResult.from_dict(match).components
    except (AttributeError, KeyError, TypeError, ValueError) as exc:
        raise InputError(f"is not a matching result ({type(exc).__name__}: {exc})", field="match") from None
    if sorted(c.component for c in components) != list(range(m)):
        raise InputError(f"must hold each of the {m} components once", field="match")
    if not isinstance(rec.get("weights"), list) or len(rec["weights"]) != m:
        raise InputError(f"must be {m} weights (n_watson + n_girdle)", field="weights")
    if not isinstance(rec.get("stage_seeds"), dict) or not isinstance(rec["stage_seeds"].get("draw"), int):
        raise InputError("must hold the draw's seed", field="stage_seeds")
    if not isinstance(rec["params"].get("draw"), list):
        raise InputError("must hold the draw sizes", field="params")


def _library_sets(config: dict, records: list[dict]) -> list[str]:
    """The distinct library-version sets recorded in ``config.json`` and the results lines."""
    found = {format_versions(v) for v in [config.get("versions")] + [r.get("versions") for r in records] if v}
    return sorted(found) or [format_versions(None)]


def recorded_versions(results_dir: str | os.PathLike) -> list[str]:
    """The library versions (mujoco, numpy, scipy) an experiment folder was made with.

    One entry per distinct set (more than one only in a folder written under several); an
    entry ``"unrecorded"`` for results older than the versions record.
    """
    src = Path(results_dir)
    config = read_json(src / "config.json") if (src / "config.json").exists() else {}
    return _library_sets(config if isinstance(config, dict) else {},
                         read_jsonl(src / "results.jsonl", check=check_record))


def _per_type_section(records: list[dict], baselines: dict[str, dict], objs: list[str],
                      algs: list[str]) -> list[str]:
    """Markdown: per grasp type, its ceiling beside the pooled sampled-back success of the
    components that are its true positive, and in how many runs the physical judgement failed them."""
    rows = []
    for o in objs:
        ceilings = type_ceilings(baselines.get(o))
        if ceilings is None:
            continue
        for k, (name, ceiling) in enumerate(zip(baselines[o]["grasp_names"], ceilings)):
            cells = []
            for a in algs:
                tps = [c for r in records if r["object"] == o and r["algorithm"] == a
                       for c in r["match"]["components"] if c["status"] == "tp" and c["matched_type"] == k]
                n = sum(c.get("sim_n", 0) for c in tps)
                failed = sum(c.get("physical_status") == "sim_fail" for c in tps)
                cells.append(f"{sum(c.get('sim_successes', 0) for c in tps) / n:.3f} ({failed}/{len(tps)} failed)"
                             if n else "—")
            rows.append([o, name, fmt(ceiling, ".3f"), *cells])
    if not rows:
        return []
    return ["### Sampled-back success per grasp type", "",
            "Each type's true-positive components, their sampled-back postures pooled over runs, beside "
            "the type's ceiling (\"auto\"); in brackets the runs whose true positive the physical judgement "
            f"failed (upper end of its Wilson 95% interval below {CEILING_FRACTION:g} × the ceiling) "
            "of the runs that found the type.", "",
            _md_table(["object", "grasp type", "ceiling", *(f"{a} offset" for a in algs)], rows), ""]


def _offset_section(records: list[dict], objs: list[str], algs: list[str]) -> list[str]:
    """Markdown: per object and grasp type, each algorithm's offset error (mm, the reference-point
    widening of :func:`graspaff.offsets.offset_widening`) over runs."""
    rows = []
    for o in objs:
        rs = [r for r in records if r["object"] == o and r.get("offset_error") is not None]
        names = next((r.get("grasp_names") for r in rs), None) or []
        for k, name in enumerate(names):
            cells = []
            for a in algs:
                errs = [r["offset_error"][k] for r in rs if r["algorithm"] == a and r["offset_error"][k] is not None]
                runs = sum(r["algorithm"] == a for r in rs)
                cells.append(f"{1000 * np.mean(errs):.1f} ± {1000 * np.std(errs):.1f} ({len(errs)}/{runs})"
                             if errs else "—")
            rows.append([o, name, *cells])
    if not rows:
        return []
    return ["### Offsets", "",
            "Offset error of each grasp type (mm): how much the error of its offset, against its true offset "
            "(the mean of `hand_s_true` over the training draw), scatters the type's reference points, "
            "RMS over the training draw (`graspaff.offsets.offset_widening`: the error in the directions the "
            "postures turn; along a girdle's axis in the hand frame no likelihood sees an offset). For `learned` "
            "the offset of the type's true-positive component (runs with one / runs), for the fixed algorithms "
            "their one offset. Mean ± std over runs.", "",
            _md_table(["object", "grasp type", *(f"{a} offset" for a in algs)], rows), ""]


def _reasons(counts: dict) -> str:
    return ", ".join(f"{k} {v}" for k, v in sorted(counts.items(), key=lambda kv: -kv[1])) or "none"


def reproduce_command(fingerprint: dict, objects: list[str], algorithms: list[str], runs: int) -> str:
    """The ``graspaff experiment`` command that regenerates a results folder, models included.

    Every setting is spelled out, so that a later version's defaults do not change what it
    runs; a ``None`` setting (the object's own bound or counts) is left out, since no flag takes
    it. Each key of the fingerprint is the flag of its name
    (``tests/pipeline/test_reproduce_command.py`` parses the command back to the configuration).
    """
    argv = ["graspaff", "experiment"]
    for key, value in {"objects": objects, "algorithms": algorithms, "runs": runs, **fingerprint}.items():
        if value is not None:
            argv += ["--" + key.replace("_", "-"),
                     ",".join(map(str, value)) if isinstance(value, (list, tuple)) else str(value)]
    return shlex.join(argv + ["--out", "DIR"])


def _reproduce_lines(fingerprint: dict, records: list[dict], objs: list[str], algs: list[str],
                     versions: list[str]) -> list[str]:
    command = reproduce_command(fingerprint, objs, algs, 1 + max(r["run"] for r in records))
    return [f"Regenerate the folder, models and demonstrations included (the same numbers, every seed "
            f"follows from the master seed), with the code at {', '.join(f'`{v}`' for v in versions)} "
            f"installed from its lock: `{command}` (DIR: an empty folder, or this one to resume it).", ""]


def _killed(invocations: list[dict]) -> str:
    """How many invocations did not end (their log line still says ``running``): killed without
    warning, or still running while the report is made."""
    n = sum(i.get("status") == "running" for i in invocations)
    return f", {n} killed without warning or still running: their wall time runs to their last finished task" if n else ""


def write_report(results_dir: str | os.PathLike, report_dir: str | os.PathLike) -> Path:
    """Write ``report.md`` and its figures for the experiment in ``results_dir``.

    Raises
    ------
    InputError
        When ``results_dir`` holds no results, or any file it reads (results, config,
        invocations, baselines, models, demonstrations) is malformed, or ``report_dir``
        cannot be written.
    """
    from graspaff.pipeline.layout import read_invocations

    t0 = time.perf_counter()
    src, dst = Path(results_dir), Path(report_dir)
    records = read_jsonl(src / "results.jsonl", check=_check_report_record)
    if not records:
        raise InputError(f"no results in {src / 'results.jsonl'}", field="results_dir")
    check_output_dir(dst, "out")
    records.sort(key=lambda r: (r["object"], r["run"], r["algorithm"]))
    objs = ordered_objects(records)
    baselines = read_baselines(src)
    records = [judge_record(r, baselines.get(r["object"])) for r in records]
    stats = aggregate(records)
    algs = algorithms_in(records)
    invocations = read_invocations(src)
    # every file the figures need is read (and validated) before anything is written
    reps = {(o, a): representative(records, o, a) for o in objs for a in algs}
    figures = {key: _figure_inputs(src, rec) for key, rec in reps.items() if rec is not None}
    config = read_json(src / "config.json") if (src / "config.json").exists() else {}
    if not isinstance(config, dict) or not isinstance(config.get("fingerprint", {}), dict):
        raise InputError("must be a dictionary with a 'fingerprint' dictionary", path=src / "config.json",
                         field="fingerprint")
    library_sets = _library_sets(config, records)
    fingerprint = config.get("fingerprint") or records[0]["params"]
    dst.mkdir(parents=True, exist_ok=True)

    md: list[str] = ["# graspaff experiment report", ""]
    versions = sorted({r["code_version"] for r in records})
    n_runs = {o: len({r["run"] for r in records if r["object"] == o}) for o in objs}
    md += [
        f"Results folder: `{src}`  ",
        f"Code version: {', '.join(f'`{v}`' for v in versions)}  ",
        f"Library versions: {'; '.join(f'`{v}`' for v in library_sets)}  ",
        f"Runs per object: {', '.join(f'{o} {n}' for o, n in n_runs.items())}  ",
        *(f"Machine: {m}  " for m in sorted({i["machine"] for i in invocations if i.get("machine")})),
        f"Wall time of the invocations: {sum(i['wall_s'] for i in invocations):.1f} s "
        f"({len(invocations)} invocation(s){_killed(invocations)}); task time summed over workers: "
        f"{sum(r['timing']['total_s'] for r in records):.1f} s (model selection "
        f"{sum(r['timing']['select_s'] for r in records):.1f} s, sampled-back physics "
        f"{sum(r['timing']['sim_s'] for r in records):.1f} s)",
        "",
        "Parameters: "
        + ", ".join(f"`{k}={'default' if v is None else v}`"
                    for k, v in sorted(fingerprint.items()))
        + " (`max_components=default`: B of the object; `n_per_type=default`: the SPEC §5 counts)",
        "",
        *_reproduce_lines(fingerprint, records, objs, algs, versions),
        "Log-likelihoods are w.r.t. Lebesgue measure on positions (m³) times the uniform probability "
        "measure on S³ for orientations; test CLL is the sum over the test draw.",
        "",
        "## Cluster recovery and fit",
        "",
    ]
    md += [f"Matching rule `{rule}`: {RULE_TEXT[rule]}." for rule in sorted({matching_rule(r) for r in records})]
    md += [
        "",
        "ARI: adjusted Rand index of the test draw's hard assignment against the grasp types (no rule "
        "involved). Mean ± standard deviation over runs; t and p: two-sample t-test (scipy.stats.ttest_ind) "
        "of the learned offset against each fixed one: `fixed`, the calibrated offset as the original study "
        "measured it, and `fixed-best`, the one offset that minimises the within-type spread of reference "
        "points on the training draw (it uses the labels: the best any fixed offset can do).",
        "",
    ]
    rows = []
    for o in objs:
        for field, label, spec in MEASURES:
            s = stats[o][field]
            if all(s[a]["n"] == 0 for a in algs):
                continue
            rows.append([o, label] + [f"{fmt(s[a]['mean'], spec)} ± {fmt(s[a]['std'], spec)}" for a in algs]
                        + [x for b in baselines_of(s) for x in (fmt(s["ttest"][b]["statistic"], ".2f"),
                                                                fmt_p(s["ttest"][b]["pvalue"]))])
    tested = baselines_of(stats[objs[0]][MEASURES[0][0]])
    md += [_md_table(["object", "measure", *(f"{a} offset" for a in algs),
                      *(x for b in tested for x in (f"t (learned − {b})", f"p (learned vs {b})"))], rows), ""]
    plot_metrics(stats, dst / "metrics.png")
    md += _offset_section(records, objs, algs)
    md += ["![TPR, PRC, ARI and test CLL per object](metrics.png)", ""]

    md += ["### Chosen combinations", "", "How often each (n_watson, n_girdle) was selected.", ""]
    rows = []
    for o in objs:
        for a in algs:
            c = Counter((r["n_watson"], r["n_girdle"]) for r in records if r["object"] == o and r["algorithm"] == a)
            rows.append([o, a, ", ".join(f"({w}, {g}) ×{n}" for (w, g), n in sorted(c.items()))])
    md += [_md_table(["object", "algorithm", "(n_watson, n_girdle) × runs"], rows), ""]

    md += ["## Physical grasp success", "",
           "Ceiling: teacher postures closed with the generic \"auto\" strategy (own synergy beside it, "
           "for reference). Model: postures sampled from the chosen models, closed with \"auto\": "
           "mean ± std over runs, and pooled over runs with its Wilson 95% interval. Floor: random postures.",
           ""]
    rows = []
    for o in objs:
        b = baselines.get(o)
        for a in algs:
            rs = [r for r in records if r["object"] == o and r["algorithm"] == a]
            s = summarize([r.get("sim_success") for r in rs])
            pooled = pooled_success(rs)
            rows.append([
                o, a,
                f"{fmt(b['ceiling_auto']['success'], '.3f')} {fmt_ci(b['ceiling_auto']['ci'])}" if b else "—",
                f"{fmt(b['ceiling_own']['success'], '.3f')}" if b else "—",
                f"{fmt(s['mean'], '.3f')} ± {fmt(s['std'], '.3f')}",
                f"{fmt(pooled['success'], '.3f')} {fmt_ci(pooled['ci'])}",
                f"{fmt(b['floor']['success'], '.3f')} {fmt_ci(b['floor']['ci'])}" if b else "—",
            ])
    md += [_md_table(["object", "algorithm", "ceiling (auto)", "teacher own synergy", "model (runs)",
                      "model (pooled)", "floor (random)"], rows), ""]
    bars: dict[str, dict[str, dict]] = {}
    for o in objs:
        b = baselines.get(o)
        bars[o] = {f"{a} offset": pooled_success([r for r in records if r["object"] == o and r["algorithm"] == a])
                   for a in algs}
        if b:
            bars[o]["ceiling (auto)"] = b["ceiling_auto"]
            bars[o]["floor (random)"] = b["floor"]
    plot_physics(bars, dst / "physics.png")
    md += ["![Sampled-back grasp success: ceiling, models, floor](physics.png)", ""]

    if baselines:
        md += ["### Teacher success per grasp type", "",
               "The ceiling split by ground-truth grasp type: \"auto\" closing, and the type's own synergy.", ""]
        rows = []
        for o in objs:
            b = baselines.get(o)
            if not b or "per_group" not in b["ceiling_auto"]:
                continue
            for name, auto, own in zip(b["grasp_names"], b["ceiling_auto"]["per_group"], b["ceiling_own"]["per_group"]):
                rows.append([o, name, str(auto["n"]), f"{fmt(auto['success'], '.3f')} {fmt_ci(auto['ci'])}",
                             f"{fmt(own['success'], '.3f')} {fmt_ci(own['ci'])}"])
        md += [_md_table(["object", "grasp type", "postures", "auto", "own synergy"], rows), ""]
        md += _per_type_section(records, baselines, objs, algs)

    md += ["### Failure reasons", "", "Counts of failed postures, summed over runs.", ""]
    rows = []
    for o in objs:
        for a in algs:
            total: Counter = Counter()
            for r in records:
                if r["object"] == o and r["algorithm"] == a:
                    total.update(r.get("sim_reasons") or {})
            rows.append([o, f"model, {a}", _reasons(total)])
        b = baselines.get(o)
        if b:
            rows.append([o, "ceiling (auto)", _reasons(b["ceiling_auto"]["reasons"])])
            rows.append([o, "floor", _reasons(b["floor"]["reasons"])])
    md += [_md_table(["object", "postures", "failure reasons"], rows), ""]

    md += ["## Representative runs", "",
           "Per object and algorithm, the run whose test CLL is closest to the median. Status: the "
           "matching rule (above) on the test draw; physical: after the simulation judgement (`sim_fail`; "
           "empty: not judged); type ceiling: the ceiling (auto) of the grasp type it is the true "
           "positive for.", ""]
    for o in objs:
        for a in algs:
            rec = reps[(o, a)]
            if rec is None:
                continue
            names = rec.get("grasp_names") or []
            ceilings = type_ceilings(baselines.get(o)) or []
            md += [f"### {o}, {a} offset (run {rec['run']})", "",
                   f"TPR {fmt(rec['tpr'], '.3f')}, PRC {fmt(rec['prc'], '.3f')}, ARI {fmt(rec.get('ari'), '.3f')}, "
                   f"test CLL "
                   f"{fmt(rec['test_cll'], '.1f')}, sampled-back success {fmt(rec.get('sim_success'), '.3f')} "
                   f"{fmt_ci(rec.get('sim_success_ci'))}", ""]
            per = {c["component"]: c for c in rec.get("sim_per_component") or []}
            rows = []
            for c in rec["match"]["components"]:
                j = c["component"]
                mt = c["majority_type"]
                sc = per.get(j, {})
                tt = c["matched_type"]
                rows.append([
                    str(j), c["kind"], fmt(rec["weights"][j], ".3f"), str(c["n_assigned"]),
                    names[mt] if mt is not None and mt < len(names) else "—",
                    fmt(c["purity"], ".2f"), c["status"], c["physical_status"],
                    str(sc.get("n", 0)), f"{fmt(sc.get('success'), '.3f')} {fmt_ci(sc.get('ci'))}",
                    fmt(ceilings[tt], ".3f") if tt is not None and tt < len(ceilings) else "—",
                    _classes(sc.get("contact_classes")),
                ])
            md += [_md_table(["component", "kind", "weight", "test samples", "majority grasp", "purity",
                              "status", "physical", "sampled", "success [95% CI]", "type ceiling", "closed as"],
                             rows), ""]
            fig_name = f"model_{o}_{a}.png"
            fig = figures[(o, a)]
            if isinstance(fig, str):
                md += [f"(no figure: {fig})", ""]
            else:
                plot_model(*fig, dst / fig_name, f"{o}, {a} offset, run {rec['run']}")
                md += [f"![{o} {a}]({fig_name})", ""]

    md += [f"Report written in {time.perf_counter() - t0:.1f} s.", ""]
    path = dst / "report.md"
    atomic_write_text(path, "\n".join(md))
    return path
