"""Any mesh as an object: an object folder (docs/own_object.md) from a user's OBJ, STL or PLY file.

:func:`object_from_mesh` loads the mesh with trimesh, checks it (units, closed surface,
orientation, volume, a plausible density), takes its mass properties from trimesh's exact
integrals at uniform density, decomposes it into convex pieces with CoACD (MuJoCo collides a
mesh as its convex hull, so a non-convex object needs convex pieces) and writes a folder that
meets docs/mjcf_conventions.md::

    DIR/object.json                    metadata (OBJECT_FORMAT): mass properties, decomposition error
    DIR/common/defaults.xml            the testbed's contact defaults, copied (checked when loaded)
    DIR/common/options.xml             the testbed's <option>, for scene.xml
    DIR/NAME/NAME.xml                  the object model: one body NAME, <inertial>, the hulls
    DIR/NAME/scene.xml                 stand-alone view
    DIR/NAME/assets/NAME_visual.stl    the checked mesh (render only)
    DIR/NAME/assets/NAME_hull_KKK.stl  the convex pieces (collision)

Every other part of the testbed takes ``DIR`` where it takes an object name
(:func:`sim.objects.get_object`). A bad mesh or argument raises
:class:`~graspaff.exceptions.InputError` naming the file and the field; nothing is written then.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import shutil
import tempfile
from importlib import metadata, resources
from pathlib import Path

import numpy as np
import trimesh

from graspaff.exceptions import InputError
from graspaff.files import check_output_dir
from sim.objects import OBJECT_FILE, OBJECT_FORMAT, OBJECT_NAME, OBJECTS

MESH_SUFFIXES = (".obj", ".stl", ".ply")
#: Largest extent (m) a hand-held object may have: the hand spans about 0.2 m, and a mesh
#: exported in millimetres (the CAD default) reads 1000 times too large, so it lands far
#: above this and is refused with the scale that converts it, never guessed.
MAX_EXTENT = 2.0
#: Smallest largest-extent (m): below a fingertip's width (the hand's capsules are 14-19 mm
#: across) nothing can be grasped; such a mesh is in the wrong units too.
MIN_EXTENT = 0.005
#: Plausible densities (kg/m³) of a solid object: a mass in grams instead of kilograms, or a
#: mesh in the wrong units, falls outside (aerogel is ~1, osmium 22,600).
DENSITY_RANGE = (1.0, 30000.0)
#: Volume (relative to the cube of the largest extent) below which a closed mesh is flat.
FLAT_VOLUME = 1e-6
REPAIRS = ("normals", "convex_hull")
"""The stated repairs: ``"normals"`` makes the winding consistent and the normals point out
(trimesh ``fix_normals``: an inside-out mesh is flipped); ``"convex_hull"`` replaces the mesh
by its convex hull (closes an open mesh; loses every concavity)."""
#: CoACD's concavity threshold (its default): the largest concavity, relative to the mesh's
#: size, a convex piece may keep.
THRESHOLD = 0.05
#: Grid points per axis on which the union of the hulls' volume is estimated.
UNION_GRID = 64
#: Grid points tested at once: bounds the (points x hull faces) array to ~30 MB.
_POINT_CHUNK = 8192


def object_from_mesh(
    path: str | os.PathLike,
    *,
    out: str | os.PathLike,
    mass: float | None = None,
    density: float | None = None,
    name: str | None = None,
    scale: float = 1.0,
    repair: str | None = None,
    threshold: float = THRESHOLD,
    seed: int = 0,
) -> Path:
    """Build the object folder ``out`` from the mesh file ``path``; returns ``out``.

    Parameters
    ----------
    path : path-like
        An OBJ, STL or PLY file, in metres (after ``scale``), in the frame the object's
        postures are given in.
    out : path-like
        The folder to write; it must not exist (or be empty).
    mass, density : float
        Exactly one: the object's mass (kg) or its uniform density (kg/m³).
    name : str, optional
        The object's name (``[a-z][a-z0-9_]*``, not a built-in object's); default: the file's
        stem, lower-cased, other characters turned into ``_``.
    scale : float
        Factor from the file's units to metres (0.001 for millimetres). Units are never guessed.
    repair : {None, "normals", "convex_hull"}
        The stated repair of a mesh that is open (``"convex_hull"``), inside out or wound
        inconsistently (``"normals"`` or ``"convex_hull"``); None refuses such a mesh.
    threshold : float
        CoACD's concavity threshold in (0, 1]; smaller gives more, tighter pieces.
    seed : int
        CoACD's seed: the same mesh, arguments and seed give the same folder, byte for byte.
    """
    path, out = Path(path), Path(out)
    _check_arguments(path, out, mass, density, scale, repair, threshold, seed)
    name = _object_name(path, name)
    mesh = _load(path)
    mesh.apply_scale(float(scale))
    mesh = _checked_solid(mesh, path, scale, repair)
    volume = float(mesh.volume)
    if mass is None:
        mass = float(density) * volume
    density = float(mass) / volume
    if not DENSITY_RANGE[0] <= density <= DENSITY_RANGE[1]:
        raise InputError(f"{mass:g} kg in {volume:.3g} m³ is a density of {density:.3g} kg/m³, outside "
                         f"[{DENSITY_RANGE[0]:g}, {DENSITY_RANGE[1]:g}]: a mass in grams, or the mesh in other units "
                         "(see scale)?", path=path, field="mass")
    hulls = _decompose(mesh, threshold, seed)
    meta = _metadata(path, name, mesh, float(mass), density, hulls, scale, repair, threshold, seed)
    _write_folder(out, name, mesh, hulls, meta, path)
    return out


def _check_arguments(path: Path, out: Path, mass, density, scale, repair, threshold, seed) -> None:
    if not path.is_file():
        raise InputError("no such file", path=path, field="mesh")
    if path.suffix.lower() not in MESH_SUFFIXES:
        raise InputError(f"unknown extension {path.suffix!r}; give an OBJ, STL or PLY file", path=path, field="mesh")
    if (mass is None) == (density is None):
        raise InputError("give exactly one of mass (kg) and density (kg/m³)", field="mass")
    for field, value in (("mass", mass), ("density", density), ("scale", scale)):
        if value is not None and (isinstance(value, bool) or not isinstance(value, (int, float))
                                  or not math.isfinite(value) or value <= 0):
            raise InputError(f"must be a positive number, got {value!r}", field=field)
    if repair is not None and repair not in REPAIRS:
        raise InputError(f"unknown repair {repair!r}; choose from {list(REPAIRS)}", field="repair")
    if isinstance(threshold, bool) or not isinstance(threshold, (int, float)) or not 0 < threshold <= 1:
        raise InputError(f"must be in (0, 1], got {threshold!r}", field="threshold")
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise InputError(f"must be an integer >= 0, got {seed!r}", field="seed")
    if out.exists() and not (out.is_dir() and not any(out.iterdir())):
        raise InputError("exists and is not an empty folder", path=out, field="out")
    check_output_dir(out, "out")  # under a regular file or in a read-only place


def _object_name(path: Path, name: str | None) -> str:
    if name is None:
        name = "".join(c if c.isalnum() else "_" for c in path.stem.lower())
    if not isinstance(name, str) or not OBJECT_NAME.fullmatch(name):
        raise InputError(f"must match [a-z][a-z0-9_]*, got {name!r}", field="name")
    if name in OBJECTS:
        raise InputError(f"{name!r} is a built-in object; choose another name", field="name")
    return name


def _load(path: Path) -> trimesh.Trimesh:
    try:
        # force="mesh" joins every part of a file (an OBJ's groups, a scene) into one mesh
        mesh = trimesh.load(str(path), force="mesh")
    except Exception as exc:  # trimesh's loaders raise anything from a malformed file
        raise InputError(f"cannot be read as a mesh ({type(exc).__name__}: {exc})", path=path, field="mesh") from None
    if not isinstance(mesh, trimesh.Trimesh) or len(mesh.faces) == 0:
        raise InputError("holds no triangles", path=path, field="mesh")
    return mesh


def _checked_solid(mesh: trimesh.Trimesh, path: Path, scale: float, repair: str | None) -> trimesh.Trimesh:
    """The mesh as a closed, outward-facing solid of plausible size, after the stated repair."""
    largest = float(mesh.extents.max())
    if not MIN_EXTENT <= largest <= MAX_EXTENT:
        hint = ("a file in millimetres needs scale 0.001, in centimetres 0.01" if largest > MAX_EXTENT
                else "a file in other units needs the scale that converts it to metres")
        raise InputError(f"largest extent {largest:.4g} m (scale {scale:g}) is outside [{MIN_EXTENT:g}, "
                         f"{MAX_EXTENT:g}] m for a hand-held object: {hint} (--scale)", path=path, field="scale")
    if repair == "convex_hull":
        mesh = mesh.convex_hull
    elif not mesh.is_watertight:
        raise InputError("is not watertight (a closed surface has a volume; this one is open): its convex hull "
                         "stands in with repair 'convex_hull' (--repair convex_hull)", path=path, field="mesh")
    elif repair == "normals":
        mesh.fix_normals()
    elif not mesh.is_winding_consistent:
        raise InputError("its faces wind inconsistently: repair 'normals' (--repair normals) makes them "
                         "consistent", path=path, field="mesh")
    with np.errstate(invalid="ignore", divide="ignore"):
        # trimesh divides by the volume for the centre of mass it computes alongside; a flat
        # mesh's zero volume is refused just below, with its own message
        volume = float(mesh.volume)
    if abs(volume) < FLAT_VOLUME * largest**3:
        raise InputError(f"has zero volume ({volume:.3g} m³ for an extent of {largest:.3g} m): a flat or "
                         "degenerate surface holds no mass", path=path, field="mesh")
    if volume < 0:
        raise InputError(f"is inside out (volume {volume:.3g} m³: its faces wind inward): repair 'normals' "
                         "(--repair normals) flips them", path=path, field="mesh")
    return mesh


def _decompose(mesh: trimesh.Trimesh, threshold: float, seed: int) -> list[trimesh.Trimesh]:
    """CoACD's convex pieces of ``mesh``, each as its own convex hull (outward faces)."""
    import coacd

    coacd.set_log_level("error")
    parts = coacd.run_coacd(coacd.Mesh(np.asarray(mesh.vertices), np.asarray(mesh.faces)),
                            threshold=float(threshold), seed=int(seed))
    return [trimesh.Trimesh(v, f).convex_hull for v, f in parts]


def union_volume(hulls: list[trimesh.Trimesh], grid: int = UNION_GRID) -> float:
    """Volume of the union of convex ``hulls``, counted on a ``grid``³ lattice of cell centres
    over their bounding box (a point is inside a hull when it is behind every face plane)."""
    lo = np.min([h.bounds[0] for h in hulls], axis=0)
    hi = np.max([h.bounds[1] for h in hulls], axis=0)
    step = (hi - lo) / grid
    axes = [lo[k] + step[k] * (np.arange(grid) + 0.5) for k in range(3)]
    points = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)
    planes = [(h.face_normals, np.einsum("ij,ij->i", h.face_normals, h.triangles[:, 0])) for h in hulls]
    count = 0
    for start in range(0, len(points), _POINT_CHUNK):
        chunk = points[start:start + _POINT_CHUNK]
        inside = np.zeros(len(chunk), dtype=bool)
        for normals, offsets in planes:
            todo = ~inside
            inside[todo] = np.all(chunk[todo] @ normals.T <= offsets, axis=1)
        count += int(inside.sum())
    return float(count * np.prod(step))


def _metadata(path: Path, name: str, mesh: trimesh.Trimesh, mass: float, density: float,
              hulls: list[trimesh.Trimesh], scale: float, repair: str | None, threshold: float, seed: int) -> dict:
    volume = float(mesh.volume)
    union = union_volume(hulls)
    return {
        "format": OBJECT_FORMAT,
        "name": name,
        "source": {"file": path.name, "sha256": hashlib.sha256(path.read_bytes()).hexdigest(),
                   "scale": float(scale), "repair": repair},
        "mass": mass,
        "density": density,
        "volume": volume,
        "com": np.asarray(mesh.center_mass, dtype=float).tolist(),
        # trimesh's moment_inertia is at unit density, about the centre of mass, object axes
        "inertia": (np.asarray(mesh.moment_inertia, dtype=float) * density).tolist(),
        "bounds": np.asarray(mesh.bounds, dtype=float).tolist(),
        "extent": np.asarray(mesh.extents, dtype=float).tolist(),
        "decomposition": {
            "method": "coacd",
            "threshold": float(threshold),
            "seed": int(seed),
            "hulls": len(hulls),
            "hull_volume": float(sum(h.volume for h in hulls)),
            "union_volume": union,
            "union_grid": UNION_GRID,
            # what the collision geometry adds to (> 0) or leaves out of (< 0) the solid
            "volume_error": (union - volume) / volume,
        },
        "versions": {"trimesh": trimesh.__version__, "coacd": metadata.version("coacd")},
    }


def _inertial(meta: dict) -> str:
    i = np.asarray(meta["inertia"])
    full = np.array([i[0, 0], i[1, 1], i[2, 2], i[0, 1], i[0, 2], i[1, 2]])
    pos = " ".join(f"{v:.9g}" for v in meta["com"])
    return f'<inertial pos="{pos}" mass="{meta["mass"]:.9g}" fullinertia="{" ".join(f"{v:.9g}" for v in full)}"/>'


def _model_xml(name: str, n_hulls: int, meta: dict) -> str:
    d = meta["decomposition"]
    hull = [f"{name}_hull_{k:03d}" for k in range(n_hulls)]
    assets = [f'    <mesh name="{name}_visual" file="assets/{name}_visual.stl"/>']
    assets += [f'    <mesh name="{h}" file="assets/{h}.stl"/>' for h in hull]
    geoms = [f'      <geom name="hull_{k:03d}" class="collision" type="mesh" mesh="{h}"/>' for k, h in enumerate(hull)]
    return "\n".join([
        "<!--",
        f"  {name} (graspaff object imported from {meta['source']['file']} by sim.mesh_import; see ../object.json).",
        "  Frame: the mesh file's own, in metres. Mass properties: trimesh's exact integrals over the",
        f"  mesh at uniform density, {meta['mass']:.6g} kg. Collision: {n_hulls} convex pieces by CoACD",
        f"  (threshold {d['threshold']:g}, seed {d['seed']}; their union's volume is "
        f"{100 * d['volume_error']:+.1f} % of the mesh's).",
        "-->",
        f'<mujoco model="{name}">',
        '  <include file="../common/defaults.xml"/>',
        "  <asset>", *assets, "  </asset>",
        "  <worldbody>",
        f'    <body name="{name}">',
        f"      {_inertial(meta)}",
        *geoms,
        f'      <geom name="visual" class="visual" type="mesh" mesh="{name}_visual"/>',
        "    </body>",
        "  </worldbody>",
        "</mujoco>",
        "",
    ])


def _scene_xml(name: str) -> str:
    return "\n".join([
        f"<!-- Stand-alone view of {name} (fixed to the world at its object frame). -->",
        f'<mujoco model="{name} scene">',
        '  <include file="../common/options.xml"/>',
        f'  <include file="{name}.xml"/>',
        "  <worldbody>",
        '    <light pos="0 0 1" dir="0 0 -1" directional="true"/>',
        "  </worldbody>",
        "</mujoco>",
        "",
    ])


def _write_folder(out: Path, name: str, mesh: trimesh.Trimesh, hulls: list[trimesh.Trimesh], meta: dict,
                  source: Path) -> None:
    """Write the folder beside ``out`` and move it into place, so a failure leaves nothing."""
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{out.name}.", dir=out.parent))
    try:
        common = resources.files("sim.models") / "mjcf" / "common"
        (tmp / "common").mkdir()
        for f in ("defaults.xml", "options.xml"):
            (tmp / "common" / f).write_bytes((common / f).read_bytes())
        assets = tmp / name / "assets"
        assets.mkdir(parents=True)
        (assets / f"{name}_visual.stl").write_bytes(mesh.export(file_type="stl"))
        for k, h in enumerate(hulls):
            (assets / f"{name}_hull_{k:03d}.stl").write_bytes(h.export(file_type="stl"))
        (tmp / name / f"{name}.xml").write_text(_model_xml(name, len(hulls), meta))
        (tmp / name / "scene.xml").write_text(_scene_xml(name))
        (tmp / OBJECT_FILE).write_text(json.dumps(meta, indent=1) + "\n")
        _check_compiles(tmp / name / f"{name}.xml", meta["mass"], source)
        if out.exists():
            out.rmdir()  # empty (checked): replaced by the finished folder
        tmp.rename(out)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise


def _check_compiles(model: Path, mass: float, source: Path) -> None:
    """MuJoCo compiles the model and gives it the mass asked for (docs/mjcf_conventions.md rule 5)."""
    import mujoco

    try:
        compiled = mujoco.MjModel.from_xml_path(str(model))
    except ValueError as exc:  # MuJoCo's compiler refuses what trimesh accepted (e.g. a sliver piece)
        raise InputError(f"MuJoCo cannot compile its model ({exc})", path=source, field="mesh") from None
    got = float(compiled.body_mass[1])
    if abs(got - mass) > 1e-6 * mass:
        raise RuntimeError(f"{model}: compiled mass {got} kg differs from {mass} kg")
