"""Mutation check of the grasp test's judgement: weaken one part at a time and show that the
tests pinning it fail (a judgement no test pins could drift without anyone noticing).

Each mutation is a textual edit of one line of ``sim/`` or of the human-like hand's description
(``models/mjcf/hand/hand.json``) in a scratch copy of the checkout (``sim``, ``graspaff``,
``models``, ``tests``); the named test subset then runs there in a fresh process. The check
passes when the unmutated copy passes and every mutant fails.
Usage::

    .venv/bin/python scripts/mutation_check.py [--tests tests/sim/test_grading.py ...]
"""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
COPIED = ("sim", "graspaff", "models", "tests", "pyproject.toml")
HAND_FILE = "models/mjcf/hand/hand.json"  # the human-like hand's description (docs/hands.md)

MUTATIONS: tuple[tuple[str, str, str, str], ...] = (
    ("displacement limit 2 cm -> 1 km", "sim/grasp_protocol.py", "MAX_DISPLACEMENT = 0.02", "MAX_DISPLACEMENT = 1000.0"),
    ("rotation limit 15 deg -> 1e9 deg", "sim/grasp_protocol.py", "MAX_ROTATION = float(np.deg2rad(15.0))",
     "MAX_ROTATION = float(np.deg2rad(1e9))"),
    ("penetration limit 2 mm -> 1 m", "sim/grasp_protocol.py", "PENETRATION_LIMIT = 0.002", "PENETRATION_LIMIT = 1.0"),
    ("push load 1 m g -> 0.01 m g", "sim/grasp_protocol.py", "PUSH_LOAD = 1.0  #", "PUSH_LOAD = 0.01  #"),
    ("push force applied at 1 % of its magnitude", "sim/controls.py",
     "    return load * scene.obj_mass * GRAVITY", "    return 0.01 * load * scene.obj_mass * GRAVITY"),
    ("contacts at the end of a push: 2 -> 1 body", "sim/grasp_protocol.py", "MIN_CONTACT_BODIES = 2", "MIN_CONTACT_BODIES = 1"),
    ("release and settle motion not counted from placement", "sim/grading.py",
     '        worst = np.fmax(np.asarray(settle_motion, dtype=np.float64), worst)', "        pass"),
    ("pinch may touch the palm", "sim/contacts.py", "    if thumb and tips and not palm:", "    if thumb and tips:"),
    ("wrap without the thumb", "sim/contacts.py", "    if palm and fingers and thumb:", "    if palm and fingers:"),
    ("auto pinches whatever is off the palm (clearance 20 mm -> 0)", HAND_FILE, '"auto_pinch_clearance": 0.02',
     '"auto_pinch_clearance": 0.0'),
    ("auto never pinches (clearance 20 mm -> 1 m)", HAND_FILE, '"auto_pinch_clearance": 0.02',
     '"auto_pinch_clearance": 1.0'),
    ("palm rays reach the palm's sides (inset 15 mm -> 5 mm)", HAND_FILE,
     '"palm_ray_inset": [0.005, 0.015]', '"palm_ray_inset": [0.005, 0.005]'),
    ("trials stopped at half the displacement limit", "sim/grading.py",
     "return bool(motion[0] > grasp_protocol.max_displacement or",
     "return bool(motion[0] > 0.5 * grasp_protocol.max_displacement or"),
    ("a release that broke a limit does not stop the trial", "sim/grasp_test.py",
     'elif grasp_protocol.stop_failed and grasp_protocol.reference != "settle" and beyond_limits(',
     'elif grasp_protocol.stop_failed and grasp_protocol.reference != "settle" and False and beyond_limits('),
    ("a push that broke a limit does not stop the trial", "sim/grasp_test.py",
     "        if grasp_protocol.stop_failed:\n", "        if False:\n"),
    ("rest speed 1 -> 1.5 mm/s", "sim/grasp_protocol.py", "REST_SPEED = 0.001  #", "REST_SPEED = 0.0015  #"),
    ("rest turn rate 0.01 -> 0.02 rad/s", "sim/grasp_protocol.py", "REST_TURN_RATE = 0.01  #",
     "REST_TURN_RATE = 0.02  #"),
    ("rest time 0.1 -> 0.05 s", "sim/grasp_protocol.py", "REST_TIME = 0.1\n", "REST_TIME = 0.05\n"),
    ("rest margin 0.75 -> 1 of the limits", "sim/grasp_protocol.py", "REST_MARGIN = 0.75", "REST_MARGIN = 1.0"),
    ("a rest's creep not carried on to the end of the push (displacement)", "sim/rest.py",
     "displacement + grasp_protocol.rest_speed * left", "displacement + 0.0 * left"),
    ("a rest's creep not carried on to the end of the push (rotation)", "sim/rest.py",
     "rotation + grasp_protocol.rest_turn_rate * left", "rotation + 0.0 * left"),
)  # fmt: skip
"""(name, file, original line fragment, weakened fragment)."""


def _copy(dest: Path) -> None:
    for name in COPIED:
        src = ROOT / name
        if src.is_dir():
            shutil.copytree(src, dest / name, ignore=shutil.ignore_patterns("__pycache__", "*.pyc"))
        else:
            shutil.copy2(src, dest / name)
    # An editable install maps the package sim.models to the checkout's models/; this link makes
    # the copy's sim.models its own models/ (found first on PYTHONPATH), so a mutated model or
    # hand description is the one the tests read.
    (dest / "sim" / "models").symlink_to(Path("..") / "models", target_is_directory=True)


def _run_tests(where: Path, tests: list[str]) -> bool:
    """True when the tests pass in the copy at ``where``."""
    env = dict(os.environ, PYTHONPATH=str(where), PYTHONDONTWRITEBYTECODE="1")
    cmd = [sys.executable, "-m", "pytest", "-x", "-q", "-p", "no:cacheprovider", *tests]
    return subprocess.run(cmd, cwd=where, env=env, capture_output=True).returncode == 0


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--tests", nargs="+", default=[
        "tests/sim/test_grading.py", "tests/sim/test_hand.py", "tests/sim/test_stopping.py", "tests/sim/test_rest.py",
        "tests/sim/test_grasp_test.py::test_auto_closes_teacher_postures_with_their_types_synergy"])
    args = ap.parse_args()
    with tempfile.TemporaryDirectory(prefix="graspaff-mutation-") as tmp:
        base = Path(tmp) / "base"
        base.mkdir()
        _copy(base)
        if not _run_tests(base, args.tests):
            print("the unmutated copy fails the tests: fix them first")
            return 1
        print(f"unmutated: {' '.join(args.tests)} pass")
        survivors = []
        for name, rel, old, new in MUTATIONS:
            work = Path(tmp) / "mutant"
            shutil.rmtree(work, ignore_errors=True)
            shutil.copytree(base, work, symlinks=True)
            path = work / rel
            text = path.read_text()
            if text.count(old) != 1:
                raise RuntimeError(f"mutation {name!r}: {old!r} occurs {text.count(old)} times in {rel}")
            path.write_text(text.replace(old, new))
            caught = not _run_tests(work, args.tests)
            print(f"{'caught  ' if caught else 'SURVIVED'}  {name}")
            if not caught:
                survivors.append(name)
    if survivors:
        print(f"{len(survivors)} mutation(s) survived: {survivors}")
        return 1
    print(f"all {len(MUTATIONS)} mutations caught")
    return 0


if __name__ == "__main__":
    sys.exit(main())
