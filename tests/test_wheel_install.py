"""A non-editable install works on its own: the wheel carries the code and the MJCF models.

The wheel is built from this checkout without build isolation (no network) and installed into
a fresh virtual environment whose only view of the dependencies is a ``.pth`` line to this
environment's site-packages (a path added that way is not scanned for ``.pth`` files, so the
editable install of this checkout stays invisible there). Everything then runs from a
temporary folder, where the checkout cannot be imported by accident.
"""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
import sysconfig
import venv
from pathlib import Path

import numpy as np
import pytest

REPO = Path(__file__).resolve().parents[1]
FIXTURE = REPO / "tests" / "sim" / "fixtures" / "known_good" / "hammer.json"

TRIAL = """
import json, sys
from pathlib import Path
import graspaff, sim
from sim.scene import MODELS_DIR
here = Path(sys.prefix).resolve()
for where in (graspaff.__file__, sim.__file__, MODELS_DIR):
    assert here in Path(where).resolve().parents, f"{where} is not inside {here}"
pose = json.loads(sys.argv[1])
res = sim.evaluate_postures("hammer", [pose["obj_p_hand"]], [pose["obj_q_hand"]],
                            synergy=pose["synergy"], n_threads=1)
print(json.dumps({"reason": str(res.reason[0]), "displacement": float(res.displacement[0])}))
"""


def _run(cmd: list[str], **kwargs) -> str:
    proc = subprocess.run([str(c) for c in cmd], capture_output=True, text=True, **kwargs)
    assert proc.returncode == 0, f"{' '.join(map(str, cmd[:4]))} ... failed:\n{proc.stderr[-3000:]}"
    return proc.stdout


@pytest.fixture(scope="module")
def installed(tmp_path_factory):
    root = tmp_path_factory.mktemp("wheel")
    # Built from a copy: setuptools leaves build/ and *.egg-info beside the sources it builds.
    source = root / "source"
    shutil.copytree(REPO, source, ignore=shutil.ignore_patterns(
        ".git", ".venv*", "build", "dist", "runs", "out", "*.egg-info", "__pycache__", ".pytest_cache"))
    _run([sys.executable, "-m", "pip", "wheel", "-q", "--no-deps", "--no-build-isolation",
          "-w", root / "dist", source])
    (wheel,) = (root / "dist").glob("graspaff-*.whl")
    env_dir = root / "venv"
    venv.create(env_dir, with_pip=False)
    python = env_dir / "bin" / "python"
    site = Path(_run([python, "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"]).strip())
    deps = {sysconfig.get_paths()["purelib"], sysconfig.get_paths()["platlib"]}
    (site / "_graspaff_test_deps.pth").write_text("\n".join(sorted(deps)) + "\n")
    _run([sys.executable, "-m", "pip", "install", "-q", "--no-deps", "--target", site, wheel])
    work = root / "elsewhere"
    work.mkdir()
    return python, work


def test_wheel_ships_the_models_and_runs_a_trial_like_the_checkout(installed):
    import sim

    python, work = installed
    pose = next(p for p in json.loads(FIXTURE.read_text())["postures"] if p["grasp_type"] == "power")
    out = _run([python, "-c", TRIAL, json.dumps(pose)], cwd=work)
    there = json.loads(out.strip().splitlines()[-1])
    here = sim.evaluate_postures("hammer", [pose["obj_p_hand"]], [pose["obj_q_hand"]],
                                 synergy=pose["synergy"], n_threads=1)
    assert there["reason"] == here.reason[0]
    assert there["displacement"] == float(here.displacement[0])


def test_installed_cli_runs_the_pipeline_from_another_folder(installed):
    python, work = installed
    args = ["--objects", "hammer", "--runs", "1", "--attempts", "2", "--steps", "3", "--max-components", "2",
            "--samples-back", "4", "--n-per-type", "30", "--draw", "24,8,8,12", "--seed", "3",
            "--executor", "serial", "--quiet", "--out", "run"]
    _run([python, "-m", "graspaff", "experiment", *args], cwd=work)
    records = [json.loads(line) for line in (work / "run" / "results.jsonl").read_text().splitlines()]
    assert sorted(r["algorithm"] for r in records) == ["fixed", "fixed-best", "learned"]
    assert all(np.isfinite(r["test_cll"]) for r in records)
