"""Where a file came from: the library versions and the code version it was made with.

Every results, model and demonstrations file records :func:`library_versions`, because MuJoCo,
numpy and scipy releases can change the numbers: a resumed experiment refuses
(:func:`check_versions`) to reuse files made under other versions, and the pipeline's cache
keys its entries by them. :func:`code_version` names the source tree a result was computed from.
"""

from __future__ import annotations

import os
import subprocess
from pathlib import Path
from typing import Any

from graspaff.exceptions import InputError

#: Libraries whose versions every results, model and demonstrations file records.
VERSIONED_LIBRARIES = ("mujoco", "numpy", "scipy")


def library_versions() -> dict[str, str | None]:
    """Installed versions of :data:`VERSIONED_LIBRARIES` (``None``: not installed).

    Read from the package metadata, so MuJoCo is never imported here (the library layer does
    not need it and must not load it).
    """
    from importlib.metadata import PackageNotFoundError, version

    out: dict[str, str | None] = {}
    for name in VERSIONED_LIBRARIES:
        try:
            out[name] = version(name)
        except PackageNotFoundError:
            out[name] = None
    return out


def format_versions(versions: dict[str, str | None] | None) -> str:
    """``"mujoco 4.0.1, numpy 2.4.6, scipy 1.17.1"`` (``unrecorded`` when there are none)."""
    if not versions:
        return "unrecorded"
    return ", ".join(f"{k} {v if v is not None else 'absent'}" for k, v in sorted(versions.items()))


def check_versions(recorded: Any, path: str | os.PathLike, field: str = "versions") -> None:
    """Refuse to reuse a file made under other library versions than the ones installed now.

    Raises
    ------
    InputError
        When ``recorded`` is not a versions mapping or differs from :func:`library_versions`;
        the message names both sets.
    """
    current = library_versions()
    if not isinstance(recorded, dict):
        raise InputError(f"no library versions recorded (this run has {format_versions(current)})",
                         path=path, field=field)
    if {k: recorded.get(k) for k in current} != current:
        raise InputError(f"made with {format_versions(recorded)}, this run has {format_versions(current)}; "
                         "use the versions it was made with, or another --out folder", path=path, field=field)


def code_version() -> str:
    """``git describe --always --dirty`` of the source tree, else ``graspaff <package version>``."""
    root = Path(__file__).resolve().parent.parent
    try:
        out = subprocess.run(
            ["git", "describe", "--always", "--dirty", "--tags"],
            cwd=root,
            capture_output=True,
            text=True,
            timeout=10,
        )
        if out.returncode == 0 and out.stdout.strip():
            return out.stdout.strip()
    except (OSError, subprocess.SubprocessError):
        pass
    from importlib.metadata import PackageNotFoundError, version

    try:
        return f"graspaff {version('graspaff')}"
    except PackageNotFoundError:  # a source checkout that is neither installed nor a git repo
        import graspaff

        return f"graspaff {getattr(graspaff, '__version__', 'unknown')}"
