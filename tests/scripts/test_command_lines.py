"""The scripts in scripts/ are thin command lines: each starts (its imports resolve), takes
``--objects a,b`` like the ``graspaff`` command, and refuses a bad argument by name with exit
status 2. What they compute is tested where it lives (graspaff.pipeline, sim)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

SCRIPTS = Path(__file__).resolve().parents[2] / "scripts"


def _run(name: str, *args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, str(SCRIPTS / f"{name}.py"), *args], capture_output=True, text=True,
                          timeout=300)


#: The scripts that take ``--objects`` (their test below starts them too).
TAKE_OBJECTS = ("calibrate_teacher", "compare_hands", "family_fixtures", "fixed_best_offsets", "race_agreement",
                "random_floor", "robustness_sweep", "shadow_levers", "tune_synergies", "verdict_agreement")


@pytest.mark.parametrize("name", sorted(p.stem for p in SCRIPTS.glob("*.py") if p.stem not in TAKE_OBJECTS))
def test_every_script_starts(name):
    proc = _run(name, "--help")
    assert proc.returncode == 0 and proc.stdout.startswith("usage:"), proc.stderr


def test_every_script_is_checked():
    assert set(TAKE_OBJECTS) <= {p.stem for p in SCRIPTS.glob("*.py")}


@pytest.mark.parametrize("name", TAKE_OBJECTS)
def test_objects_are_one_comma_separated_argument(name, tmp_path):
    proc = _run(name, "--objects", "hammer,teapot", "--out", str(tmp_path / "never"))
    assert proc.returncode == 2 and "argument --objects: unknown object(s) ['teapot']" in proc.stderr, proc.stderr
    assert not (tmp_path / "never").exists()


def test_family_fixtures_refuses_a_grasp_type_of_none_of_its_objects():
    proc = _run("family_fixtures", "--objects", "hammer,spoon", "--grasps", "power,rim")
    assert proc.returncode == 2 and "--grasps: ['rim'] are grasp types of none of hammer, spoon" in proc.stderr, proc.stderr


def test_a_grasp_protocol_override_is_refused_by_its_field(tmp_path):
    proc = _run("verdict_agreement", "--candidate", "reference:push_lod=0", "--out", str(tmp_path / "never"))
    assert proc.returncode == 2 and "--candidate: 'push_lod=0' is not field=value" in proc.stderr, proc.stderr
    assert not (tmp_path / "never").exists()


def test_the_synergy_search_refuses_a_bad_protocol_and_a_bad_hand(tmp_path):
    proc = _run("tune_synergies", "--grasp-protocol", "default:push_lod=0", "--out", str(tmp_path / "never"))
    assert proc.returncode == 2 and "--grasp-protocol: 'push_lod=0' is not field=value" in proc.stderr, proc.stderr
    proc = _run("tune_synergies", "--hand", "robot", "--objects", "hammer_handle", "--per-type", "1",
                "--iterations", "1", "--out", str(tmp_path / "out"))
    assert proc.returncode == 2 and "error: hand: unknown hand 'robot'" in proc.stderr, proc.stderr
    assert not (tmp_path / "out").exists()


def test_show_grasp_renders_headless_or_says_why_not(tmp_path):
    """Without MUJOCO_GL the script finds EGL or OSMesa before MuJoCo is imported (imported first,
    MuJoCo fixes a windowed backend, which fails headless) and writes the picture; with no working
    backend it says so and exits 3."""
    import os

    out = tmp_path / "rim.png"
    env = {k: v for k, v in os.environ.items() if k != "MUJOCO_GL"}
    proc = subprocess.run([sys.executable, str(SCRIPTS / "show_grasp.py"), "--object", "plate", "--grasp", "rim",
                           "--width", "64", "--height", "48", "--out", str(out)],
                          capture_output=True, text=True, timeout=300, env=env)  # fmt: skip
    if proc.returncode == 3:  # a machine with neither backend
        assert "no offscreen OpenGL backend" in proc.stderr and not out.exists()
    else:
        assert proc.returncode == 0 and out.stat().st_size > 0, proc.stderr
    broken = subprocess.run([sys.executable, str(SCRIPTS / "show_grasp.py"), "--object", "plate", "--out",
                             str(tmp_path / "never.png")], capture_output=True, text=True, timeout=300,
                            env=dict(env, MUJOCO_GL="no-such-backend"))  # fmt: skip
    assert broken.returncode == 3 and "MUJOCO_GL=no-such-backend" in broken.stderr
    assert not (tmp_path / "never.png").exists()
