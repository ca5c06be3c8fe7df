"""``graspaff demo``: the main job, a reduced experiment on the hammer with its report."""

from __future__ import annotations

import os
from pathlib import Path

from graspaff.pipeline.config import ExperimentConfig
from graspaff.pipeline.report import write_report
from graspaff.pipeline.runner import run_experiment
from graspaff.pipeline.table import summary_table

#: The reduced experiment of ``graspaff demo`` (hammer only; sized to finish in < 5 min on 2 cores).
DEMO_CONFIG = ExperimentConfig(objects=("hammer",), runs=3, attempts=10, steps=20, samples_back=100)


def run_demo(out_dir: str | os.PathLike, *, workers: int | None = None, progress: bool = True) -> Path:
    """Hammer demonstrations, a reduced experiment, physics sampled back, and the report.

    The experiment of :data:`DEMO_CONFIG` (3 runs, 10 EM attempts, 100 postures sampled back per
    model). With ``progress`` it reports every finished task on stderr and prints the summary
    table and the report's path on stdout. Resumable like every experiment.

    Returns the path of the Markdown report (``out_dir/report/report.md``).
    """
    out = Path(out_dir)
    records = run_experiment(DEMO_CONFIG, out, workers=workers, progress=progress)
    report = write_report(out, out / "report")
    if progress:
        print(summary_table(records))
        print(f"report: {report}")
    return report
