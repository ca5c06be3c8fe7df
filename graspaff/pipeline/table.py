"""The experiment's plain-text summary table (printed by ``graspaff experiment`` and ``demo``)."""

from __future__ import annotations

from graspaff.pipeline.records import ResultsRecord
from graspaff.statistics import summarize


def summary_table(records: list[ResultsRecord]) -> str:
    """Plain-text table: mean TPR, PRC, test CLL and sampled-back success per object and algorithm."""
    lines = [f"{'object':14s}{'algorithm':12s}{'runs':>5s}{'TPR':>8s}{'PRC':>8s}{'test CLL':>11s}{'sim':>8s}"]
    for obj, alg in sorted({(r.object, r.algorithm) for r in records}):
        rs = [r for r in records if r.object == obj and r.algorithm == alg]
        m = {f: summarize([getattr(r, f) for r in rs])["mean"] for f in ("tpr", "prc", "test_cll", "success")}
        lines.append(f"{obj:14s}{alg:12s}{len(rs):5d}{m['tpr']:8.3f}{m['prc']:8.3f}{m['test_cll']:11.1f}"
                     f"{m['success']:8.3f}")
    return "\n".join(lines)
