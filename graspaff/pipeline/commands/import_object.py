"""``graspaff import-object MESH --mass KG --out DIR``: an object folder from a user's mesh.

::

    graspaff import-object mug.stl --mass 0.3 --out objects/mug [--name mug] [--scale 0.001]
        [--density KG_M3 instead of --mass] [--repair normals|convex_hull] [--threshold 0.05] [--seed 0]

The folder (docs/own_object.md) is what ``graspaff evaluate --object DIR`` and
``sim.evaluate_postures(DIR, ...)`` take.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

from graspaff.pipeline.commands._args import add_command

NAME = "import-object"
#: Decomposition error (relative volume) above which the command suggests a smaller threshold.
TIGHT = 0.05
HELP = "make an object folder from an OBJ/STL/PLY mesh (mass properties, convex decomposition)"


def add_parser(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    from sim.mesh_import import REPAIRS, THRESHOLD

    p = add_command(subparsers, NAME, HELP, run, description="Check a mesh (units, closed surface, orientation, "
                    "volume), take its mass properties from trimesh, decompose it into convex pieces with CoACD and "
                    "write an object folder that every --object flag and sim.evaluate_postures accept "
                    "(docs/own_object.md). Prints the folder's metadata, the decomposition's error included.")
    p.add_argument("mesh", type=Path, help="the mesh file (.obj, .stl, .ply), in metres after --scale")
    p.add_argument("--out", type=Path, required=True, help="the folder to write (must not exist, or be empty)")
    mass = p.add_mutually_exclusive_group(required=True)
    mass.add_argument("--mass", type=float, help="the object's mass, kg")
    mass.add_argument("--density", type=float, help="its uniform density, kg/m³ (instead of --mass)")
    p.add_argument("--name", default=None, help="object name (default: the file's stem)")
    p.add_argument("--scale", type=float, default=1.0, help="factor from the file's units to metres (0.001: mm)")
    p.add_argument("--repair", choices=REPAIRS, default=None,
                   help="the stated repair of an inside-out (normals) or open (convex_hull) mesh; default: refuse it")
    p.add_argument("--threshold", type=float, default=THRESHOLD, help="CoACD's concavity threshold, (0, 1]")
    p.add_argument("--seed", type=int, default=0, help="CoACD's seed (same seed, same folder)")
    return p


def run(args: argparse.Namespace) -> int:
    from graspaff.files import read_json
    from sim.mesh_import import object_from_mesh
    from sim.objects import OBJECT_FILE

    start = time.perf_counter()
    out = object_from_mesh(args.mesh, out=args.out, mass=args.mass, density=args.density, name=args.name,
                           scale=args.scale, repair=args.repair, threshold=args.threshold, seed=args.seed)
    meta = read_json(out / OBJECT_FILE)
    d = meta["decomposition"]
    print(f"{meta['name']}: {meta['mass']:.4g} kg, {meta['volume'] * 1e6:.4g} cm³ ({meta['density']:.4g} kg/m³), "
          f"extent {' x '.join(f'{e * 100:.3g}' for e in meta['extent'])} cm")
    print(f"collision: {d['hulls']} convex pieces (CoACD threshold {d['threshold']:g}, seed {d['seed']}); their "
          f"union is {100 * d['volume_error']:+.1f} % of the mesh's volume")
    if abs(d["volume_error"]) > TIGHT:
        print(f"  (more than {100 * TIGHT:g} %: a smaller --threshold gives more, tighter pieces)")
    print(json.dumps({"written": str(out), "seconds": round(time.perf_counter() - start, 1)}))
    return 0
