"""Generate the committed meshes of the spray bottle, plate and spoon models (:mod:`sim.meshes`).

Usage::

    python scripts/make_meshes.py              # write models/mjcf/<object>/assets/*.stl
    python scripts/make_meshes.py --check      # exit 1 if a committed mesh is stale or missing
    python scripts/make_meshes.py --inertial   # print each model's <inertial> element
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from sim.meshes import BUILDERS, build_files, check, inertial_element, write_files

MODELS_DIR = Path(__file__).resolve().parents[1] / "models" / "mjcf"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--check", action="store_true", help="compare instead of writing")
    parser.add_argument("--root", type=Path, default=MODELS_DIR, help="models/mjcf directory")
    parser.add_argument("--inertial", action="store_true", help="print each model's <inertial>")
    args = parser.parse_args(argv)
    if args.inertial:
        for name in BUILDERS:
            print(f"{name}: {inertial_element(name)}")
        return 0
    if args.check:
        problems = check(args.root)
        for p in problems:
            print(p)
        print("meshes up to date" if not problems else f"{len(problems)} mesh file(s) stale")
        return 1 if problems else 0
    files = build_files()
    write_files(files, args.root)
    print(f"wrote {len(files)} mesh files under {args.root}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
