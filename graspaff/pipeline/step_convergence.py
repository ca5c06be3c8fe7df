"""Is a grasp-test verdict converged in the time step? A sweep of settings against a finer step
(``scripts/step_convergence.py`` is its command line; docs/sim.md, "A verdict converged in the
time step").

A simulated success fraction counts only if refining the integrator does not move it. For each
setting (``field=value,...`` overrides of the default grasp protocol, e.g. a softer contact or a
smaller step, ``""`` for the default itself) the test runs on the verdict-agreement mix
(:mod:`graspaff.pipeline.verdict_agreement`) at the setting's step and at a step
``refinement`` times finer, and :func:`~graspaff.pipeline.verdict_agreement.agreement` compares
the two under :data:`~graspaff.pipeline.verdict_agreement.CONVERGENCE_CRITERIA`. One more row,
the chaos floor, runs the default at a step changed by 1 part in 2000: what flips there flips
under any perturbation, and no step can remove it.

Every run is a results file of the verdict-agreement cache in ``out`` (one folder, one mix per
object), so a rerun or a longer list of settings reuses every run already made.
"""

from __future__ import annotations

import os
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from graspaff.files import atomic_write_json, atomic_write_text
from graspaff.pipeline.verdict_agreement import CONVERGENCE_CRITERIA, measure
from sim.grasp_protocol import DEFAULT_PROTOCOL, parse_protocol
from sim.scene import load_scene

FLOOR_PERTURBATION = 1.0005
"""The chaos floor's step, relative to the default's: a change far below any discretisation error."""


def _label(setting: str, timestep: float) -> str:
    fields = [f for f in setting.split(",") if f and not f.startswith("timestep=")]
    return "default:" + ",".join([*fields, f"timestep={timestep:g}"])


def setting_step(setting: str, scene_step: float) -> float:
    """The time step a setting runs at: its own ``timestep=``, else the default protocol's (the
    scene's when that is ``none``), before an object's step divisor (which the finer reference
    keeps, so it is as many times finer for that object too)."""
    return parse_protocol(f"default:{setting}" if setting else "default").step_on(scene_step)


def sweep(out: str | os.PathLike, objects: Sequence[str], n: int, seed: int, settings: Sequence[str],
          refinement: float = 4.0, floor: bool = True, n_threads: int | None = None) -> dict[str, Any]:
    """Run every setting at its step and ``refinement`` times finer; write and return the table.

    Parameters
    ----------
    out : path-like
        Folder of the mix, every run's results and the summary (``convergence.json``,
        ``convergence.md``).
    objects, n, seed
        The mix (:func:`graspaff.pipeline.verdict_agreement.measure`).
    settings : sequence of str
        ``field=value,...`` of :class:`sim.grasp_protocol.GraspProtocol` over the default; a
        setting's ``timestep`` is the coarse step (default the default protocol's).
    refinement : float
        How many times finer the reference step is (> 1).
    floor : bool
        Also measure the chaos floor (:data:`FLOOR_PERTURBATION`).

    Returns
    -------
    dict
        ``rows``: per setting its label, coarse and fine step and the agreement summary;
        ``criteria``.
    """
    if not refinement > 1:
        raise ValueError(f"refinement: the reference step must be finer, got a factor {refinement!r}")
    for setting in settings:
        try:
            parse_protocol(f"default:{setting}" if setting else "default")
        except ValueError as exc:
            raise ValueError(f"settings: {setting!r}: {exc}") from None
    scene_step = float(load_scene(objects[0]).model.opt.timestep)
    comparisons = []
    for setting in settings:
        coarse = setting_step(setting, scene_step)
        comparisons.append((setting or "default", _label(setting, coarse / refinement), _label(setting, coarse),
                            coarse))
    if floor:
        step = DEFAULT_PROTOCOL.step_on(scene_step)
        comparisons.append(("chaos floor", _label("", step * FLOOR_PERTURBATION), _label("", step), step))
    rows = []
    for name, reference, candidate, coarse in comparisons:
        print(f"{name}: {candidate} against {reference}", file=sys.stderr, flush=True)
        summary = measure(out, objects, n, seed, (reference, parse_protocol(reference)),
                          (candidate, parse_protocol(candidate)), n_threads, CONVERGENCE_CRITERIA)
        rows.append({"setting": name, "timestep": coarse, "reference": reference, "summary": summary})
    result = {"rows": rows, "criteria": CONVERGENCE_CRITERIA, "refinement": refinement}
    out = Path(out)
    atomic_write_json(out / "convergence.json", result)
    atomic_write_text(out / "convergence.md", markdown(result))
    return result


def markdown(result: dict[str, Any]) -> str:
    """One row per setting: per object the verdict agreement with the finer step and the change
    of the success fraction (points), and the CPU of the coarse run relative to the default's."""
    rows = result["rows"]
    objects = list(rows[0]["summary"]["objects"])
    base = next((r for r in rows if r["setting"] == "default"), rows[0])["summary"]["cpu_s"]["candidate"]
    lines = ["| setting | step | " + " | ".join(objects) + " | overall | CPU vs default | criteria |",
             "| --- | --- |" + " --- |" * len(objects) + " --- | --- | --- |"]
    for r in rows:
        s = r["summary"]
        cells = [f"{100 * o['agreement']:.1f} % ({100 * o['success_gap']:+.1f})" for o in s["objects"].values()]
        lines.append(f"| {r['setting']} | {1000 * r['timestep']:g} ms | " + " | ".join(cells)
                     + f" | {100 * s['agreement']:.2f} % | {s['cpu_s']['candidate'] / base:.2f} x "
                     + f"| {'met' if s['passed'] else 'not met'} |")
    c = result["criteria"]
    lines += ["", f"Each cell: verdict agreement with the same setting at a step {result['refinement']:g} x finer "
              "(in brackets: the success fraction's change, points, coarse minus fine). Criteria: agreement "
              f">= {100 * c['per_object']:g} % per object and every object's success within "
              f"{100 * c['object_success_gap']:g} points. The chaos floor is the default against itself at a step "
              f"{FLOOR_PERTURBATION - 1:.2%} longer."]
    return "\n".join(lines) + "\n"
