"""Markdown report with PNG figures of an experiment folder (``graspaff report DIR --out R``).

Contents (``R/report.md``, figures beside it):

* parameters, code version(s), library versions (mujoco, numpy, scipy) and run time;
* the matching rule of the results (:mod:`graspaff.matching`);
* TPR, PRC, ARI, test CLL and the physically judged TPR/PRC per object and algorithm: mean,
  standard deviation, two-sample t-test (:func:`graspaff.statistics.compare_algorithms`), bar
  chart ``metrics.png`` with standard-deviation error bars;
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

Several folders make one report when no object is in two of them (``graspaff report DIR DIR2
--out R``): each object's numbers, bounds and figures are those of the folder that ran it, the
header gives each folder's provenance and regenerating command, and each table compares the
algorithms within one object, so nothing mixes folders. This is how a study whose objects ran at
different code (or settings) is reported as one.

The folder is read through :mod:`graspaff.pipeline.layout`'s readers, the ones the runner uses
(every file validated before anything is written); the numbers are
:mod:`~graspaff.pipeline.report.analysis`, the figures :mod:`~graspaff.pipeline.report.figures`,
the Markdown :mod:`~graspaff.pipeline.report.sections`. The report needs only the learning
library and matplotlib (no simulator).
"""

from __future__ import annotations

import os
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Sequence

from graspaff.exceptions import InputError
from graspaff.files import atomic_write_text, check_output_dir
from graspaff.pipeline.layout import read_bounds, read_config, read_invocations, read_results
from graspaff.pipeline.records import ResultsRecord, ResultsStore
from graspaff.pipeline.report import sections
from graspaff.pipeline.report.analysis import aggregate, algorithms_in, ordered_objects, physics_bars, representative
from graspaff.pipeline.report.figures import figure_inputs, plot_metrics, plot_model, plot_physics


@dataclass(frozen=True)
class _Folder:
    """One experiment folder's files, validated: its results records and the bounds of their objects."""

    src: Path
    records: list[ResultsRecord]
    bounds: dict[str, dict[str, Any]]
    config: dict[str, Any] | None
    invocations: list[dict]

    @classmethod
    def read(cls, src: Path) -> _Folder:
        bounds = read_bounds(src)
        records = read_results(src, bounds)
        if not records:
            raise InputError(f"no results in {src / 'results.jsonl'}", field="results_dir")
        objs = {r.object for r in records}
        return cls(src, records, {o: b for o, b in bounds.items() if o in objs}, read_config(src),
                   read_invocations(src))


def _read_folders(results_dirs: str | os.PathLike | Sequence[str | os.PathLike]) -> list[_Folder]:
    """Every folder read; an object whose results two of them hold is refused, naming both."""
    srcs = [results_dirs] if isinstance(results_dirs, (str, os.PathLike)) else list(results_dirs)
    if not srcs:
        raise InputError("no results folder given", field="results_dir")
    folders = [_Folder.read(Path(src)) for src in srcs]
    owner: dict[str, Path] = {}
    for folder in folders:
        for obj in sorted({r.object for r in folder.records}):
            if obj in owner:
                raise InputError(f"{obj!r} has results in both {owner[obj]} and {folder.src}: a report takes "
                                 "each object from one folder", field="results_dir")
            owner[obj] = folder.src
    return folders


def write_report(results_dirs: str | os.PathLike | Sequence[str | os.PathLike],
                 report_dir: str | os.PathLike) -> Path:
    """Write ``report.md`` and its figures for the experiment in ``results_dirs``: one folder, or
    several that share no object (each object reported from its own folder).

    Raises
    ------
    InputError
        When a folder holds no results, an object has results in two folders, or any file it
        reads (results, config, invocations, bounds, models, demonstrations) is malformed, or
        ``report_dir`` cannot be written.
    """
    t0 = time.perf_counter()
    folders = _read_folders(results_dirs)
    dst = Path(report_dir)
    check_output_dir(dst, "out")
    records = sorted((r for f in folders for r in f.records), key=lambda r: r.key)
    bounds = {o: b for f in folders for o, b in f.bounds.items()}
    source = {r.object: f.src for f in folders for r in f.records}
    objs = ordered_objects(records)
    algs = algorithms_in(records)
    stats = aggregate(records)
    # every file the figures need is read (and validated) before anything is written
    reps = {(o, a): representative(records, o, a) for o in objs for a in algs}
    figures = {key: figure_inputs(source[rec.object], rec) for key, rec in reps.items() if rec is not None}
    dst.mkdir(parents=True, exist_ok=True)

    md = sections.header_section([(f.src, f.records, f.config, f.invocations) for f in folders], objs, algs)
    md += sections.recovery_section(stats, records, objs, algs)
    plot_metrics(stats, dst / "metrics.png")
    md += sections.offset_section(records, objs, algs)
    md += ["![TPR, PRC, ARI and test CLL per object](metrics.png)", ""]
    md += sections.combinations_section(records, objs, algs)
    md += sections.physics_section(records, bounds, objs, algs)
    plot_physics(physics_bars(records, bounds, objs, algs), dst / "physics.png")
    md += ["![Sampled-back grasp success: ceiling, models, floor](physics.png)", ""]
    if bounds:
        md += sections.teacher_section(bounds, objs)
        md += sections.per_type_section(records, bounds, objs, algs)
    md += sections.failure_section(records, bounds, objs, algs)
    md += sections.REPRESENTATIVE_INTRO
    for (o, a), rec in reps.items():
        if rec is None:
            continue
        md += sections.representative_section(rec, bounds.get(o))
        fig = figures[(o, a)]
        if isinstance(fig, str):
            md += [f"(no figure: {fig})", ""]
        else:
            plot_model(*fig, dst / f"model_{o}_{a}.png", f"{o}, {a} offset, run {rec.run}")
            md += [f"![{o} {a}](model_{o}_{a}.png)", ""]

    md += [f"Report written in {time.perf_counter() - t0:.1f} s.", ""]
    path = dst / "report.md"
    atomic_write_text(path, "\n".join(md))
    return path


def recorded_versions(results_dir: str | os.PathLike) -> list[str]:
    """The library versions (mujoco, numpy, scipy) an experiment folder was made with.

    One entry per distinct set (more than one only in a folder written under several); an
    entry ``"unrecorded"`` for results older than the versions record.
    """
    src = Path(results_dir)
    return sections.library_sets(read_config(src), ResultsStore(src / "results.jsonl").records())
