"""The report's Markdown: number formats, tables, and one function per section.

Each section function takes the folder's judged results records
(:class:`~graspaff.pipeline.records.ResultsRecord`), bounds and the like, and returns the
section's lines; the numbers come from :mod:`~graspaff.pipeline.report.analysis`.
"""

from __future__ import annotations

import math
import shlex
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from graspaff.matching import CEILING_FRACTION, MIN_COVERAGE, MIN_PURITY
from graspaff.pipeline.arguments import OFF
from graspaff.pipeline.defaults import DEFAULT_RACE, DEFAULT_SEQUENTIAL
from graspaff.pipeline.layout import type_ceilings
from graspaff.pipeline.records import ResultsRecord
from graspaff.pipeline.report.analysis import (
    MEASURES,
    chosen_combinations,
    comparisons_of,
    failure_reasons,
    of,
    offset_errors,
    pooled_success,
    type_success,
)
from graspaff.provenance import format_versions
from graspaff.statistics import summarize

#: What each matching rule of :data:`graspaff.matching.MATCHING_RULES` means, for the report.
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


def fmt_ci(ci: Sequence[float | None] | None) -> str:
    """``[low, high]`` with 3 decimals; missing or nan as an em dash."""
    if not ci or ci[0] is None or not math.isfinite(ci[0]):
        return "—"
    return f"[{ci[0]:.3f}, {ci[1]:.3f}]"


def md_table(header: list[str], rows: list[list[str]]) -> str:
    """A Markdown table."""
    lines = ["| " + " | ".join(header) + " |", "|" + "|".join(" --- " for _ in header) + "|"]
    lines += ["| " + " | ".join(row) + " |" for row in rows]
    return "\n".join(lines)


def _classes(counts: dict | None) -> str:
    """How a component's successful postures closed (``GraspResults.contact_class`` counts),
    so a component of a precision type that closes as wraps shows it."""
    if not counts:
        return "—"
    return ", ".join(f"{k} {v}" for k, v in counts.items() if v) or "—"


def _reasons(counts: dict) -> str:
    return ", ".join(f"{k} {v}" for k, v in sorted(counts.items(), key=lambda kv: -kv[1])) or "none"


def library_sets(config: dict[str, Any] | None, records: list[ResultsRecord]) -> list[str]:
    """The distinct library-version sets recorded in ``config.json`` and the results lines."""
    found = {format_versions(v) for v in [(config or {}).get("versions")] + [r.versions for r in records] if v}
    return sorted(found) or [format_versions(None)]


def reproduce_command(fingerprint: dict, objects: list[str], algorithms: list[str], runs: int) -> str:
    """The ``graspaff experiment`` command that regenerates a results folder, models included.

    Every setting is spelled out, so that a later version's defaults do not change what it
    runs; a ``None`` setting (the object's own bound or counts) is left out, since no flag takes
    it. Each key of the fingerprint is the flag of its name
    (``tests/pipeline/test_reproduce_command.py`` parses the command back to the configuration).
    """
    argv = ["graspaff", "experiment"]
    settings = {"objects": objects, "algorithms": algorithms, "runs": runs, **fingerprint}
    for key, default in (("race", DEFAULT_RACE), ("sequential", DEFAULT_SEQUENTIAL)):
        if key not in fingerprint and default is not None:
            # A fingerprint without a race selected exactly, one without a sequential judgement
            # simulated every posture (as every folder made before them did): spelled out where
            # the default has one. Not otherwise, so that the command of an old folder runs with
            # its own code, which has no such flag.
            settings[key] = OFF
    for key, value in settings.items():
        if value is not None:
            argv += ["--" + key.replace("_", "-"),
                     ",".join(map(str, value)) if isinstance(value, (list, tuple)) else str(value)]
    return shlex.join(argv + ["--out", "DIR"])


def _killed(invocations: list[dict]) -> str:
    """How many invocations did not end (their log line still says ``running``): killed without
    warning, or still running while the report is made."""
    n = sum(i.get("status") == "running" for i in invocations)
    return f", {n} killed without warning or still running: their wall time runs to their last finished task" if n else ""


def header_section(folders: Sequence[tuple[Path, list[ResultsRecord], dict[str, Any] | None, list[dict]]],
                   objs: list[str], algs: list[str]) -> list[str]:
    """Title and, for each folder (its path, records, config and invocations), its provenance
    (code and library versions, machine, times), parameters and the command that regenerates it."""
    lines = ["# graspaff experiment report", ""]
    if len(folders) > 1:
        lines += [f"Made from {len(folders)} results folders that share no object: each object's numbers, "
                  "bounds and figures are those of its own folder, and every comparison is within one "
                  "object.", ""]
    for src, records, config, invocations in folders:
        own = [o for o in objs if any(r.object == o for r in records)]
        if len(folders) > 1:
            lines += [f"## Folder `{src}`: {', '.join(own)}", ""]
        lines += _provenance(src, records, config, invocations, own, [a for a in algs if any(r.algorithm == a for r in records)])
    return lines + [
        "Log-likelihoods are w.r.t. Lebesgue measure on positions (m³) times the uniform probability "
        "measure on S³ for orientations; test CLL is the sum over the test draw.",
        "",
    ]


def _provenance(src: Path, records: list[ResultsRecord], config: dict[str, Any] | None,
                invocations: list[dict], objs: list[str], algs: list[str]) -> list[str]:
    fingerprint = (config or {}).get("fingerprint") or records[0].params
    versions = sorted({r.code_version for r in records})
    n_runs = {o: len({r.run for r in records if r.object == o}) for o in objs}
    # One command per number of runs: a folder whose objects reached different runs (a study
    # still running, or resumed with fewer objects) is regenerated as it is, not extended.
    by_runs: dict[int, list[str]] = {}
    for o in objs:
        by_runs.setdefault(1 + max(r.run for r in records if r.object == o), []).append(o)
    commands = " then ".join(f"`{reproduce_command(fingerprint, group, algs, runs)}`"
                             for runs, group in sorted(by_runs.items(), reverse=True))
    return [
        f"Results folder: `{src}`  ",
        f"Code version: {', '.join(f'`{v}`' for v in versions)}  ",
        f"Library versions: {'; '.join(f'`{v}`' for v in library_sets(config, records))}  ",
        f"Runs per object: {', '.join(f'{o} {n}' for o, n in n_runs.items())}  ",
        *(f"Machine: {m}  " for m in sorted({i["machine"] for i in invocations if i.get("machine")})),
        f"Wall time of the invocations: {sum(i['wall_s'] for i in invocations):.1f} s "
        f"({len(invocations)} invocation(s){_killed(invocations)}); task time summed over workers: "
        f"{sum(r.timing['total_s'] for r in records):.1f} s (model selection "
        f"{sum(r.timing['select_s'] for r in records):.1f} s, sampled-back physics "
        f"{sum(r.timing['sim_s'] for r in records):.1f} s)",
        "",
        "Parameters: "
        + ", ".join(f"`{k}={'default' if v is None else v}`"
                    for k, v in sorted({"race": OFF, "sequential": OFF, **fingerprint}.items()))
        + " (`max_components=default`: B of the object; `n_per_type=default`: the docs/spec.md §5 counts"
        + (f"; `race={OFF}`: the exact model selection, every EM attempt run to the end"
           if "race" not in fingerprint else "; `race=[steps, keep]`: model selection raced, docs/mixture.md")
        + (f"; `sequential={OFF}`: every sampled-back posture simulated)"
           if "sequential" not in fingerprint else "; `sequential=[first, batch]`: the sequential judgement, "
           "docs/experiments.md)"),
        "",
        f"Regenerate the folder, models and demonstrations included (the same numbers, every seed "
        f"follows from the master seed), with the code at {', '.join(f'`{v}`' for v in versions)} "
        f"installed from its lock: {commands} (DIR: an empty folder, or this one to resume it"
        + "".join(f"; code older than the `--{flag}` flag has no `--{flag} {OFF}` and {what}"
                  for flag, what in (("race", "always selects exactly"), ("sequential", "simulates every posture"))
                  if f"--{flag} {OFF}" in commands) + ").",
        "",
    ]


def recovery_section(stats: dict, records: list[ResultsRecord], objs: list[str], algs: list[str]) -> list[str]:
    """The matching rule(s), and every measure per object and algorithm with the t-tests of
    ``learned`` against the comparison algorithms (``stats``: :func:`analysis.aggregate`)."""
    md = ["## Cluster recovery and fit", ""]
    md += [f"Matching rule `{rule}`: {RULE_TEXT[rule]}." for rule in sorted({r.match.rule for r in records})]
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
                        + [x for b in comparisons_of(s) for x in (fmt(s["ttest"][b]["statistic"], ".2f"),
                                                                  fmt_p(s["ttest"][b]["pvalue"]))])
    tested = comparisons_of(stats[objs[0]][MEASURES[0][0]])
    return md + [md_table(["object", "measure", *(f"{a} offset" for a in algs),
                           *(x for b in tested for x in (f"t (learned − {b})", f"p (learned vs {b})"))], rows), ""]


def offset_section(records: list[ResultsRecord], objs: list[str], algs: list[str]) -> list[str]:
    """Per object and grasp type, each algorithm's offset error (mm, the reference-point
    widening of :func:`graspaff.offsets.offset_widening`) over runs."""
    rows = []
    for o in objs:
        names = next((r.grasp_names for r in records if r.object == o and r.offset_error is not None), None) or []
        for k, name in enumerate(names):
            cells = []
            for a in algs:
                errs, runs = offset_errors(records, o, a, k)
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
            md_table(["object", "grasp type", *(f"{a} offset" for a in algs)], rows), ""]


def combinations_section(records: list[ResultsRecord], objs: list[str], algs: list[str]) -> list[str]:
    """How often each (n_watson, n_girdle) was selected."""
    rows = [[o, a, ", ".join(f"({w}, {g}) ×{n}" for (w, g), n in sorted(chosen_combinations(records, o, a).items()))]
            for o in objs for a in algs]
    return ["### Chosen combinations", "", "How often each (n_watson, n_girdle) was selected.", "",
            md_table(["object", "algorithm", "(n_watson, n_girdle) × runs"], rows), ""]


def physics_section(records: list[ResultsRecord], bounds: dict[str, dict], objs: list[str],
                    algs: list[str]) -> list[str]:
    """Ceiling, the models' sampled-back success (over runs and pooled) and floor."""
    md = ["## Physical grasp success", "",
          "Ceiling: teacher postures closed with the generic \"auto\" strategy (own synergy beside it, "
          "for reference). Model: postures sampled from the chosen models, closed with \"auto\": "
          "mean ± std over runs, and pooled over runs with its Wilson 95% interval. Floor: random postures.",
          ""]
    rows = []
    for o in objs:
        b = bounds.get(o)
        for a in algs:
            rs = of(records, o, a)
            s = summarize([r.success for r in rs])
            pooled = pooled_success(rs)
            rows.append([
                o, a,
                f"{fmt(b['ceiling_auto']['success'], '.3f')} {fmt_ci(b['ceiling_auto']['ci'])}" if b else "—",
                f"{fmt(b['ceiling_own']['success'], '.3f')}" if b else "—",
                f"{fmt(s['mean'], '.3f')} ± {fmt(s['std'], '.3f')}",
                f"{fmt(pooled['success'], '.3f')} {fmt_ci(pooled['ci'])}",
                f"{fmt(b['floor']['success'], '.3f')} {fmt_ci(b['floor']['ci'])}" if b else "—",
            ])
    return md + [md_table(["object", "algorithm", "ceiling (auto)", "teacher own synergy", "model (runs)",
                           "model (pooled)", "floor (random)"], rows), ""]


def teacher_section(bounds: dict[str, dict], objs: list[str]) -> list[str]:
    """The ceiling split by ground-truth grasp type."""
    rows = []
    for o in objs:
        b = bounds.get(o)
        if not b or "per_group" not in b["ceiling_auto"]:
            continue
        for name, auto, own in zip(b["grasp_names"], b["ceiling_auto"]["per_group"], b["ceiling_own"]["per_group"]):
            rows.append([o, name, str(auto["trials"]), f"{fmt(auto['success'], '.3f')} {fmt_ci(auto['ci'])}",
                         f"{fmt(own['success'], '.3f')} {fmt_ci(own['ci'])}"])
    return ["### Teacher success per grasp type", "",
            "The ceiling split by ground-truth grasp type: \"auto\" closing, and the type's own synergy.", "",
            md_table(["object", "grasp type", "postures", "auto", "own synergy"], rows), ""]


def per_type_section(records: list[ResultsRecord], bounds: dict[str, dict], objs: list[str],
                     algs: list[str]) -> list[str]:
    """Per grasp type, its ceiling beside the pooled sampled-back success of the components
    that are its true positive, and in how many runs the physical judgement failed them."""
    rows, unjudged = [], []
    for o in objs:
        ceilings = type_ceilings(bounds.get(o))
        if ceilings is None:
            continue
        reasons = bounds[o].get("not_judgeable", {})
        for k, (name, ceiling) in enumerate(zip(bounds[o]["grasp_names"], ceilings)):
            cells = []
            for a in algs:
                t = type_success(of(records, o, a), k)
                judged = f"{t['failed']}/{t['runs']} failed" + ("; not judgeable" if name in reasons else "")
                cells.append(f"{t['successes'] / t['trials']:.3f} ({judged})" if t["trials"] else "—")
            rows.append([o, name, fmt(ceiling, ".3f"), *cells])
        unjudged += [f"- {o} {name}: not judgeable, {why}; its true positives keep their matching status."
                     for name, why in reasons.items()]
    if not rows:
        return []
    return ["### Sampled-back success per grasp type", "",
            "Each type's true-positive components, their sampled-back postures pooled over runs, beside "
            "the type's ceiling (\"auto\"); in brackets the runs whose true positive the physical judgement "
            f"failed (upper end of its Wilson 95% interval below {CEILING_FRACTION:g} × the ceiling) "
            "of the runs that found the type.", "",
            md_table(["object", "grasp type", "ceiling", *(f"{a} offset" for a in algs)], rows), "",
            *([*unjudged, ""] if unjudged else [])]


def failure_section(records: list[ResultsRecord], bounds: dict[str, dict], objs: list[str],
                    algs: list[str]) -> list[str]:
    """Counts of failed postures by reason: the models', the ceiling's and the floor's."""
    rows = []
    for o in objs:
        for a in algs:
            rows.append([o, f"model, {a}", _reasons(failure_reasons(records, o, a))])
        b = bounds.get(o)
        if b:
            rows.append([o, "ceiling (auto)", _reasons(b["ceiling_auto"]["reasons"])])
            rows.append([o, "floor", _reasons(b["floor"]["reasons"])])
    return ["### Failure reasons", "", "Counts of failed postures, summed over runs.", "",
            md_table(["object", "postures", "failure reasons"], rows), ""]


REPRESENTATIVE_INTRO = [
    "## Representative runs", "",
    "Per object and algorithm, the run whose test CLL is closest to the median. Status: the "
    "matching rule (above) on the test draw; physical: after the simulation judgement (`sim_fail`; "
    "empty: not judged); type ceiling: the ceiling (auto) of the grasp type it is the true "
    "positive for.", ""]


def representative_section(rec: ResultsRecord, bounds: dict | None) -> list[str]:
    """One representative run: its measures and a table of its components (the figure's line
    is the caller's)."""
    names = rec.grasp_names or []
    ceilings = type_ceilings(bounds) or []
    md = [f"### {rec.object}, {rec.algorithm} offset (run {rec.run})", "",
          f"TPR {fmt(rec.tpr, '.3f')}, PRC {fmt(rec.prc, '.3f')}, ARI {fmt(rec.ari, '.3f')}, "
          f"test CLL "
          f"{fmt(rec.test_cll, '.1f')}, sampled-back success {fmt(rec.success, '.3f')} "
          f"{fmt_ci(rec.success_ci)}", ""]
    per = {c["component"]: c for c in rec.per_component}
    rows = []
    for c in rec.match.components:
        j, mt, tt = c.component, c.majority_type, c.matched_type
        sc = per.get(j, {})
        rows.append([
            str(j), c.kind, fmt(rec.weights[j], ".3f"), str(c.n_assigned),
            names[mt] if mt is not None and mt < len(names) else "—",
            fmt(c.purity, ".2f"), c.status, c.physical_status,
            str(sc.get("trials", 0)), f"{fmt(sc.get('success'), '.3f')} {fmt_ci(sc.get('ci'))}",
            fmt(ceilings[tt], ".3f") if tt is not None and tt < len(ceilings) else "—",
            _classes(sc.get("contact_classes")),
        ])
    return md + [md_table(["component", "kind", "weight", "test samples", "majority grasp", "purity",
                           "status", "physical", "sampled", "success [95% CI]", "type ceiling", "closed as"],
                          rows), ""]
