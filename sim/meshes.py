"""The meshes of the spray bottle, plate and spoon models, built from ``sim/objects.py``.

Every number comes from ``sim/objects.py``. Each object gets full visual meshes (smooth,
watertight surfaces) and collision pieces that are each convex, because MuJoCo collides a
mesh as its convex hull: the plate's rim and wall are rings of thin convex sectors (so a
finger can reach under the rim), the spoon's bowl is a cap plus a ring of thin convex shell
patches, the bottle's shoulder is a convex frustum (body, neck, head and trigger are MuJoCo
primitives and need no mesh).

All meshes are in the object frame (no geom ``pos``/``quat`` is needed in the MJCF), as binary
STL, from deterministic arithmetic only, so a rerun reproduces every file byte for byte:
:func:`build_files` makes them, :func:`check` compares a fresh build with the files under a
models folder, and ``scripts/make_meshes.py`` writes them into the checkout. The MJCF
``<inertial>`` of each mesh-built object is :func:`inertial_element`. Needs ``trimesh`` (the
``sim`` extra).
"""

from __future__ import annotations

import tempfile
from collections.abc import Callable, Mapping
from pathlib import Path

import numpy as np
import trimesh

from sim.objects import PLATE, SPOON, SPRAY_BOTTLE, ObjectSpec

#: Angular sectors of the plate's rim and wall rings. 16 keeps the inscribed-polygon error
#: at the outer rim below 2.5 mm (R (1 - cos(pi/16))) with 33 collision geoms in all.
PLATE_SECTORS = 16
#: The spoon bowl's collision pieces: a central cap out to SPOON_RING_EDGES[0] (its hull fills
#: at most bowl_depth * 0.3**2 = 0.9 mm of the hollow) and rings between the edges (fractions
#: of the bowl outline), each cut into SPOON_BOWL_PATCHES patches; a patch's hull bulges at
#: most about 0.3 mm into the hollow.
SPOON_BOWL_PATCHES = 12
SPOON_RING_EDGES = (0.3, 0.65, 1.0)
#: Angular resolution of the smooth visual surfaces of revolution.
VISUAL_SECTIONS = 96


def _hull(points: np.ndarray) -> trimesh.Trimesh:
    """Convex hull of a point cloud, as a watertight mesh with outward normals."""
    return trimesh.convex.convex_hull(np.asarray(points, dtype=float))


def _revolve(profile_rz: np.ndarray, sections: int = VISUAL_SECTIONS) -> trimesh.Trimesh:
    """Solid of revolution about +z of a closed (radius, z) profile given counter-clockwise."""
    mesh = trimesh.creation.revolve(np.asarray(profile_rz, dtype=float), sections=sections)
    mesh.merge_vertices()
    mesh.fix_normals()
    return mesh


def _ring_points(radius: float, z: float, angles: np.ndarray) -> np.ndarray:
    return np.column_stack([radius * np.cos(angles), radius * np.sin(angles), np.full(angles.shape, z)])


# --------------------------------------------------------------------------------------
# Plate
# --------------------------------------------------------------------------------------


def plate_profile(spec: ObjectSpec = PLATE) -> dict[str, np.ndarray]:
    """Cross-section quads (radius, z) of the plate's flat bottom, sloped wall and flat rim.

    The plate is a shell of thickness ``t`` around a centre line that runs flat at height t/2
    out to ``well_radius``, rises as a straight wall to the rim's inner edge
    ``radius - rim_width`` and runs flat at ``height - t/2`` out to ``radius``; so the
    underside is at z = 0 and the rim top at z = height. Each quad is counter-clockwise.
    """
    d = spec.dims
    t, rw, h, big_r = d["thickness"], d["well_radius"], d["height"], d["radius"]
    r_in = big_r - d["rim_width"]
    p1 = np.array([rw, t / 2])
    p2 = np.array([r_in, h - t / 2])
    along = (p2 - p1) / np.linalg.norm(p2 - p1)
    normal = np.array([along[1], -along[0]])  # points down-outward, to the plate's underside
    half = normal * t / 2
    return {
        "bottom": np.array([[0.0, 0.0], [rw, 0.0], [rw, t], [0.0, t]]),
        "wall": np.array([p1 + half, p2 + half, p2 - half, p1 - half]),
        "rim": np.array([[r_in, h - t], [big_r, h - t], [big_r, h], [r_in, h]]),
    }


def _sector(quad_rz: np.ndarray, a0: float, a1: float, n_arc: int = 4) -> trimesh.Trimesh:
    """Convex hull of a (radius, z) quad swept about +z from angle a0 to a1."""
    angles = np.linspace(a0, a1, n_arc)
    pts = [_ring_points(r, z, angles) for r, z in quad_rz]
    return _hull(np.concatenate(pts))


def plate_meshes(spec: ObjectSpec = PLATE) -> dict[str, trimesh.Trimesh]:
    """Visual plate (smooth solid of revolution) and the convex rim and wall sectors."""
    prof = plate_profile(spec)
    d = spec.dims
    t, rw, h, big_r = d["thickness"], d["well_radius"], d["height"], d["radius"]
    r_in = big_r - d["rim_width"]
    wall_lo, wall_hi = prof["wall"][0], prof["wall"][1]  # underside points of the wall
    # Closed outline of the whole cross-section, counter-clockwise in (r, z): underside
    # outward, round the rim's outer edge, top surface back to the axis.
    outline = np.array(
        [
            [0.0, 0.0],
            [rw, 0.0],
            [wall_lo[0], max(wall_lo[1], 0.0)],
            wall_hi,
            [r_in, h - t],
            [big_r, h - t],
            [big_r, h],
            [r_in, h],
            prof["wall"][2],
            prof["wall"][3],
            [rw, t],
            [0.0, t],
        ]
    )
    meshes = {"plate_visual": _revolve(outline)}
    edges = np.linspace(0.0, 2.0 * np.pi, PLATE_SECTORS + 1)
    for k in range(PLATE_SECTORS):
        meshes[f"plate_rim_{k:02d}"] = _sector(prof["rim"], edges[k], edges[k + 1])
        meshes[f"plate_wall_{k:02d}"] = _sector(prof["wall"], edges[k], edges[k + 1])
    return meshes


# --------------------------------------------------------------------------------------
# Spray bottle
# --------------------------------------------------------------------------------------


def spray_bottle_meshes(spec: ObjectSpec = SPRAY_BOTTLE) -> dict[str, trimesh.Trimesh]:
    """Visual bottle (body, shoulder, neck as one smooth solid) and the convex shoulder."""
    d = spec.dims
    big_r, body_h = d["body_radius"], d["body_height"]
    neck_r = d["neck_radius"]
    shoulder_top = body_h + d["shoulder_height"]
    neck_top = shoulder_top + d["neck_height"]
    # A rounded base edge (a quarter circle of radius neck_r / 2) so the visual looks blown.
    e = neck_r / 2
    arc = np.linspace(-np.pi / 2, 0.0, 7)
    base_edge = np.column_stack([big_r - e + e * np.cos(arc), e + e * np.sin(arc)])
    outline = np.vstack(
        [
            [[0.0, 0.0]],
            base_edge,
            [[big_r, body_h], [neck_r, shoulder_top], [neck_r, neck_top], [0.0, neck_top]],
        ]
    )
    angles = np.linspace(0.0, 2.0 * np.pi, 48, endpoint=False)
    shoulder = _hull(
        np.concatenate([_ring_points(big_r, body_h, angles), _ring_points(neck_r, shoulder_top, angles)])
    )
    return {"spray_bottle_visual": _revolve(outline), "spray_bottle_shoulder": shoulder}


# --------------------------------------------------------------------------------------
# Spoon
# --------------------------------------------------------------------------------------


def spoon_bowl_surface(rho: np.ndarray, phi: np.ndarray, spec: ObjectSpec = SPOON) -> tuple[np.ndarray, np.ndarray]:
    """Points of the bowl's concave (upper, +x) and convex (lower) surfaces.

    The bowl is an elliptic paraboloid shell: outline an ellipse of half-axes
    ``bowl_width/2`` (y) and ``bowl_length/2`` (z) centred at z = handle_length +
    bowl_length/2; the concave face is x = -bowl_depth (1 - rho^2), rho in [0, 1] the
    normalised elliptic radius, so the rim lies at x = 0 and the lowest point of the concave
    face bowl_depth below it; the convex face is ``bowl_thickness`` below the concave one.
    """
    d = spec.dims
    a, b = d["bowl_width"] / 2, d["bowl_length"] / 2
    zc = d["handle_length"] + b
    y = a * rho * np.cos(phi)
    z = zc + b * rho * np.sin(phi)
    x_top = -d["bowl_depth"] * (1.0 - rho**2)
    top = np.stack([x_top, y, z], axis=-1)
    bottom = np.stack([x_top - d["bowl_thickness"], y, z], axis=-1)
    return top, bottom


def _bowl_visual(spec: ObjectSpec, n_rho: int = 16, n_phi: int = 64) -> trimesh.Trimesh:
    """Closed thin shell: concave face, convex face and the band joining them at the rim."""
    rho = np.linspace(0.0, 1.0, n_rho + 1)[1:]
    phi = np.linspace(0.0, 2.0 * np.pi, n_phi, endpoint=False)
    rr, pp = np.meshgrid(rho, phi, indexing="ij")
    top, bottom = spoon_bowl_surface(rr, pp, spec)
    c_top, c_bot = spoon_bowl_surface(np.zeros(1), np.zeros(1), spec)
    verts = np.concatenate([c_top, c_bot, top.reshape(-1, 3), bottom.reshape(-1, 3)])
    n_ring = n_rho * n_phi

    def top_idx(i: int, j: int) -> int:
        return 2 + i * n_phi + (j % n_phi)

    def bot_idx(i: int, j: int) -> int:
        return 2 + n_ring + i * n_phi + (j % n_phi)

    faces = []
    for j in range(n_phi):
        faces.append([0, top_idx(0, j), top_idx(0, j + 1)])
        faces.append([1, bot_idx(0, j + 1), bot_idx(0, j)])
        for i in range(n_rho - 1):
            faces.append([top_idx(i, j), top_idx(i + 1, j), top_idx(i + 1, j + 1)])
            faces.append([top_idx(i, j), top_idx(i + 1, j + 1), top_idx(i, j + 1)])
            faces.append([bot_idx(i, j), bot_idx(i + 1, j + 1), bot_idx(i + 1, j)])
            faces.append([bot_idx(i, j), bot_idx(i, j + 1), bot_idx(i + 1, j + 1)])
        last = n_rho - 1
        faces.append([top_idx(last, j), bot_idx(last, j), bot_idx(last, j + 1)])
        faces.append([top_idx(last, j), bot_idx(last, j + 1), top_idx(last, j + 1)])
    mesh = trimesh.Trimesh(verts, np.array(faces), process=True)
    mesh.fix_normals()
    return mesh


def spoon_meshes(spec: ObjectSpec = SPOON) -> dict[str, trimesh.Trimesh]:
    """Visual bowl shell and its convex collision pieces (a cap and a ring of patches)."""
    meshes = {"spoon_bowl_visual": _bowl_visual(spec)}
    phi_all = np.linspace(0.0, 2.0 * np.pi, 48, endpoint=False)
    rho_cap = np.linspace(0.0, SPOON_RING_EDGES[0], 4)
    rr, pp = np.meshgrid(rho_cap, phi_all, indexing="ij")
    top, bottom = spoon_bowl_surface(rr, pp, spec)
    meshes["spoon_bowl_cap"] = _hull(np.concatenate([top.reshape(-1, 3), bottom.reshape(-1, 3)]))
    edges = np.linspace(0.0, 2.0 * np.pi, SPOON_BOWL_PATCHES + 1)
    for ring, (r0, r1) in enumerate(zip(SPOON_RING_EDGES[:-1], SPOON_RING_EDGES[1:])):
        for k in range(SPOON_BOWL_PATCHES):
            rr, pp = np.meshgrid(np.linspace(r0, r1, 4), np.linspace(edges[k], edges[k + 1], 4), indexing="ij")
            top, bottom = spoon_bowl_surface(rr, pp, spec)
            points = np.concatenate([top.reshape(-1, 3), bottom.reshape(-1, 3)])
            meshes[f"spoon_bowl_{ring}_{k:02d}"] = _hull(points)
    return meshes


def _box(lo: np.ndarray, hi: np.ndarray) -> trimesh.Trimesh:
    lo, hi = np.asarray(lo, dtype=float), np.asarray(hi, dtype=float)
    return trimesh.creation.box(extents=hi - lo, transform=trimesh.transformations.translation_matrix((lo + hi) / 2))


def spray_bottle_head_boxes(spec: ObjectSpec = SPRAY_BOTTLE) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """Corners (lo, hi) of the head and trigger boxes, for the MJCF primitives and the mass."""
    d = spec.dims
    neck_top = d["body_height"] + d["shoulder_height"] + d["neck_height"]
    head_front = d["head_length"] - d["head_back"]
    half_w, half_tw, half_td = d["head_width"] / 2, d["trigger_width"] / 2, d["trigger_depth"] / 2
    return {
        "head": (
            np.array([-d["head_back"], -half_w, neck_top]),
            np.array([head_front, half_w, neck_top + d["head_height"]]),
        ),
        "trigger": (
            np.array([d["trigger_offset"] - half_td, -half_tw, neck_top - d["trigger_length"]]),
            np.array([d["trigger_offset"] + half_td, half_tw, neck_top]),
        ),
    }


def _mass_solids(name: str) -> list[trimesh.Trimesh]:
    """Disjoint closed solids whose union is the object's true shape (visual geometry)."""
    if name == "spray_bottle":
        boxes = spray_bottle_head_boxes()
        return [spray_bottle_meshes()["spray_bottle_visual"]] + [_box(lo, hi) for lo, hi in boxes.values()]
    if name == "plate":
        return [plate_meshes()["plate_visual"]]
    if name == "spoon":
        d = SPOON.dims
        half_t, half_w = d["handle_thickness"] / 2, d["handle_width"] / 2
        handle = _box(np.array([-half_t, -half_w, 0.0]), np.array([half_t, half_w, d["handle_length"]]))
        return [handle, spoon_meshes()["spoon_bowl_visual"]]
    raise ValueError(f"name: no mesh-built object {name!r}; known: {', '.join(BUILDERS)}")


def mass_properties(name: str) -> dict[str, np.ndarray | float]:
    """Mass, centre of mass and inertia about it (object axes) of an object at uniform density.

    Computed by trimesh from the exact (visual) solids, scaled to ``ObjectSpec.mass``; the
    MJCF ``<inertial>`` of each mesh-built object is this result (:func:`inertial_element`).
    """
    from sim.objects import get_object

    mass = get_object(name).mass
    solid = trimesh.util.concatenate(_mass_solids(name))
    density = mass / solid.volume
    return {
        "mass": mass,
        "volume": float(solid.volume),
        "com": np.asarray(solid.center_mass, dtype=float),
        "inertia": np.asarray(solid.moment_inertia, dtype=float) * density,
    }


def inertial_element(name: str) -> str:
    """The MJCF ``<inertial>`` element holding :func:`mass_properties` of ``name``."""
    props = mass_properties(name)
    i = props["inertia"]
    # Exact zeros where symmetry makes a term vanish (round-off leaves ~1e-20 there).
    full = np.array([i[0, 0], i[1, 1], i[2, 2], i[0, 1], i[0, 2], i[1, 2]])
    full[np.abs(full) < 1e-9 * np.abs(full).max()] = 0.0
    com = np.where(np.abs(props["com"]) < 1e-12, 0.0, props["com"])
    pos = " ".join(f"{v:.9g}" for v in com)
    inertia = " ".join(f"{v:.9g}" for v in full)
    return f'<inertial pos="{pos}" mass="{props["mass"]:.9g}" fullinertia="{inertia}"/>'


BUILDERS: Mapping[str, Callable[[], dict[str, trimesh.Trimesh]]] = {
    "spray_bottle": spray_bottle_meshes,
    "plate": plate_meshes,
    "spoon": spoon_meshes,
}


def build_files() -> dict[Path, bytes]:
    """Every mesh file as ``{path relative to models/mjcf: binary STL bytes}``."""
    files: dict[Path, bytes] = {}
    for obj, build in BUILDERS.items():
        for name, mesh in build().items():
            if not (mesh.is_watertight and mesh.volume > 0):
                raise RuntimeError(f"mesh {obj}/{name} is not a closed positive-volume surface")
            files[Path(obj) / "assets" / f"{name}.stl"] = mesh.export(file_type="stl")
    return files


def write_files(files: Mapping[Path, bytes], root: Path) -> None:
    """Write ``files`` (:func:`build_files`) under ``root``, each through a temporary file."""
    for rel, data in files.items():
        path = root / rel
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_suffix(path.suffix + ".tmp")
        tmp.write_bytes(data)
        tmp.replace(path)


def check(root: Path) -> list[str]:
    """Regenerate into a temporary directory; return the files under ``root`` (a models/mjcf
    folder) that differ from it, are missing or are not the generator's."""
    with tempfile.TemporaryDirectory() as tmp:
        fresh_root = Path(tmp)
        files = build_files()
        write_files(files, fresh_root)
        problems = []
        for rel in sorted(files):
            committed = root / rel
            if not committed.exists():
                problems.append(f"{rel}: missing")
            elif committed.read_bytes() != (fresh_root / rel).read_bytes():
                problems.append(f"{rel}: differs from a fresh generation")
        for obj in BUILDERS:
            for stale in sorted((root / obj / "assets").glob("*.stl")):
                if stale.relative_to(root) not in files:
                    problems.append(f"{stale.relative_to(root)}: not produced by the generator")
    return problems
