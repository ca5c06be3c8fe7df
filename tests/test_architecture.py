"""The three layers of docs/architecture.md hold: import contracts kept, complete, and able to fail.

The contracts are ``[tool.importlinter]`` in ``pyproject.toml``: the pipeline above the testbed
``sim`` above the learning library; the library imports no simulator, plotting, Ray or pipeline;
no import cycles between sibling modules. ``graspaff report`` needs only the library.
"""

from __future__ import annotations

import pkgutil
import shutil
import subprocess
import sys
import textwrap
import tomllib
from pathlib import Path

import grimp
import pytest

import graspaff

ROOT = Path(__file__).resolve().parents[1]
#: ``graspaff`` modules that are not the library: the pipeline layer and the ``python -m`` entry.
NOT_LIBRARY = {"pipeline", "__main__"}

LINT = "import sys; from importlinter.cli import lint_imports; sys.exit(lint_imports(no_cache=True, no_logo=True))"


def _contracts() -> dict[str, dict]:
    config = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["importlinter"]
    return {c["id"]: c for c in config["contracts"]}


def _library_modules() -> set[str]:
    return {f"graspaff.{m.name}" for m in pkgutil.iter_modules(graspaff.__path__) if m.name not in NOT_LIBRARY}


def _lint(cwd: Path) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-c", LINT], cwd=cwd, capture_output=True, text=True,
                          env={"PYTHONPATH": str(cwd), "PATH": "/usr/bin:/bin"}, timeout=300)


def test_the_import_contracts_are_kept():
    res = _lint(ROOT)
    assert res.returncode == 0, res.stdout + res.stderr
    assert f"{len(_contracts())} kept, 0 broken" in res.stdout


def test_the_library_layer_lists_every_library_module():
    contracts = _contracts()
    layer = {m.strip() for m in contracts["layers"]["layers"][-1].split(":")}
    library = _library_modules()
    assert layer == library, f"missing from the library layer: {library - layer}; not modules: {layer - library}"
    assert set(contracts["library"]["source_modules"]) == library
    assert contracts["layers"]["layers"][:2] == ["graspaff.pipeline", "sim"]
    # graspaff/__init__ is in no layer of its own (it contains the pipeline): it may only gather the library.
    graph = grimp.build_graph("graspaff")
    assert graph.find_modules_directly_imported_by("graspaff") <= library


@pytest.mark.parametrize("edit", ["import sim.objects\n", "import mujoco\n", "from graspaff.pipeline import layout\n"])
def test_a_library_module_that_imports_upwards_breaks_the_contracts(tmp_path, edit):
    for name in ("graspaff", "sim"):
        shutil.copytree(ROOT / name, tmp_path / name, ignore=shutil.ignore_patterns("__pycache__", "models"))
    shutil.copy(ROOT / "pyproject.toml", tmp_path)
    victim = tmp_path / "graspaff" / "rotations.py"
    victim.write_text(victim.read_text() + edit)
    res = _lint(tmp_path)
    assert res.returncode == 1, res.stdout + res.stderr
    assert "BROKEN" in res.stdout and "graspaff.rotations" in res.stdout


def test_report_runs_with_only_the_library(tmp_path):
    """``graspaff report`` on a finished experiment with ``sim``, ``mujoco`` and ``dm_control`` unimportable."""
    from graspaff.pipeline.cli import main

    exp = tmp_path / "exp"
    assert main(["experiment", "--objects", "hammer", "--runs", "1", "--attempts", "2", "--steps", "3",
                 "--max-components", "1", "--samples-back", "0", "--n-per-type", "30", "--draw", "24,8,8,12",
                 "--executor", "serial", "--quiet", "--out", str(exp)]) == 0
    script = textwrap.dedent("""
        import sys

        class Blocker:
            def find_spec(self, name, path=None, target=None):
                if name.partition(".")[0] in {"sim", "mujoco", "dm_control"}:
                    raise ModuleNotFoundError(f"{name} is blocked: the report must need only the library")
                return None

        sys.meta_path.insert(0, Blocker())
        from graspaff.pipeline.cli import main
        status = main(sys.argv[1:])
        assert not {m.partition(".")[0] for m in sys.modules} & {"sim", "mujoco", "dm_control"}
        sys.exit(status)
    """)
    res = subprocess.run([sys.executable, "-c", script, "report", str(exp), "--out", str(tmp_path / "report")],
                         capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stdout + res.stderr
    assert (tmp_path / "report" / "report.md").read_text().startswith("# graspaff experiment report")
    # the blocker bites: a command that simulates cannot start under it
    res = subprocess.run([sys.executable, "-c", script, "evaluate", str(exp / "models" / "hammer" / "run000_learned.json"),
                          "--object", "hammer", "--samples", "1"], capture_output=True, text=True, timeout=300)
    assert res.returncode != 0 and "is blocked" in res.stderr
