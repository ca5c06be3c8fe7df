"""Render a grasp posture to a PNG offscreen, after the hand has closed on the object.

The posture comes from a known-good fixture (``--fixture`` with ``--grasp``/``--index``) or
from the command line (``--p X Y Z --q W X Y Z``, the hand frame in the object frame). The
scene and the closing phase are exactly the grasp test's (``sim.grasp_test``): the hand is
placed with its fingers open, the synergy's servo targets are held for the close phase, and
the picture shows the resulting state, before any perturbation.

Rendering needs an offscreen OpenGL backend. ``MUJOCO_GL`` is honoured when set; otherwise
EGL is tried, then OSMesa. When none works the script says so and exits with status 3.

Examples::

    python scripts/show_grasp.py --object plate --grasp rim            # docs/images/plate_rim.png
    python scripts/show_grasp.py --object spoon --p 0 -0.05 0.05 --q 1 0 0 0 --synergy power \\
        --out /tmp/spoon.png
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]

FIXTURE_DIR = REPO / "tests" / "sim" / "fixtures" / "known_good"
IMAGE_DIR = REPO / "docs" / "images"
NO_GL_EXIT = 3
_PROBE = "import mujoco; c = mujoco.GLContext(16, 16); c.make_current(); c.free()"


def find_gl_backend() -> tuple[str | None, list[str]]:
    """First offscreen backend that can make a GL context, probed in a subprocess.

    Returns the backend name (or None) and one line per failed backend. A subprocess is used
    because MuJoCo fixes its backend at import time and a failed EGL/OSMesa load can abort.
    """
    requested = os.environ.get("MUJOCO_GL")
    candidates = [requested] if requested else ["egl", "osmesa"]
    failures = []
    for backend in candidates:
        env = dict(os.environ, MUJOCO_GL=backend)
        if backend == "osmesa":
            env.setdefault("PYOPENGL_PLATFORM", "osmesa")
        proc = subprocess.run([sys.executable, "-c", _PROBE], env=env, capture_output=True, text=True)
        if proc.returncode == 0:
            return backend, failures
        last = (proc.stderr.strip().splitlines() or ["exit status %d" % proc.returncode])[-1]
        failures.append(f"MUJOCO_GL={backend}: {last}")
    return None, failures


def load_fixture_posture(object_name: str, grasp: str | None, index: int, path: Path | None = None) -> dict:
    """The ``index``-th posture of grasp type ``grasp`` (any type when None) in a fixture."""
    path = path or FIXTURE_DIR / f"{object_name}.json"
    if not path.is_file():
        raise ValueError(f"fixture: no fixture file {path}")
    postures = json.loads(path.read_text())["postures"]
    chosen = [p for p in postures if grasp is None or p["grasp_type"] == grasp]
    if not chosen:
        types = sorted({p["grasp_type"] for p in postures})
        raise ValueError(f"grasp: no posture of type {grasp!r} in {path}; it has {types}")
    if not 0 <= index < len(chosen):
        raise ValueError(f"index: {index} out of range, {len(chosen)} posture(s) of type {grasp!r}")
    return chosen[index]


def render(object_name: str, obj_p_hand, obj_q_hand, synergy: str, out: Path, *, width: int = 800,
           height: int = 600, azimuth: float = 135.0, elevation: float = -20.0, distance: float = 0.45,
           collision: bool = False, hand: str = "human") -> Path:
    """Close ``hand`` on one posture and write the picture to ``out`` (PNG)."""
    import mujoco
    import numpy as np
    from PIL import Image

    from sim.grasp_test import close_hand

    scene, data = close_hand(object_name, obj_p_hand, obj_q_hand, synergy, hand=hand)
    model = scene.model
    hand_origin = data.xpos[scene.hand_body_ids[0]]
    obj_com = data.xipos[model.body(f"{object_name}/{object_name}").id]
    camera = mujoco.MjvCamera()
    camera.lookat[:] = 0.5 * (hand_origin + obj_com)
    camera.distance, camera.azimuth, camera.elevation = distance, azimuth, elevation
    option = mujoco.MjvOption()
    if collision:
        option.geomgroup[:] = [0, 0, 0, 1, 0, 0]
    model.vis.global_.offwidth = max(model.vis.global_.offwidth, width)
    model.vis.global_.offheight = max(model.vis.global_.offheight, height)
    with mujoco.Renderer(model, height, width) as renderer:
        renderer.update_scene(data, camera, option)
        pixels = renderer.render()
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_suffix(".tmp.png")
    Image.fromarray(np.asarray(pixels)).save(tmp)
    tmp.replace(out)
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--object", required=True, help="object name (a key of sim.objects.OBJECTS)")
    parser.add_argument("--grasp", help="grasp type to take from the fixture")
    parser.add_argument("--index", type=int, default=0, help="which posture of that type (default 0)")
    parser.add_argument("--fixture", type=Path, help="fixture JSON (default tests/sim/fixtures/known_good/<object>.json)")
    parser.add_argument("--p", type=float, nargs=3, metavar=("X", "Y", "Z"), help="obj_p_hand (m)")
    parser.add_argument("--q", type=float, nargs=4, metavar=("W", "X", "Y", "Z"), help="obj_q_hand")
    parser.add_argument("--synergy", help="closing synergy (default: the fixture's, else auto)")
    parser.add_argument("--out", type=Path, help="PNG path (default docs/images/<object>_<grasp>.png)")
    parser.add_argument("--width", type=int, default=800)
    parser.add_argument("--height", type=int, default=600)
    parser.add_argument("--azimuth", type=float, default=135.0, help="camera azimuth (deg)")
    parser.add_argument("--elevation", type=float, default=-20.0, help="camera elevation (deg)")
    parser.add_argument("--distance", type=float, default=0.45, help="camera distance (m)")
    parser.add_argument("--collision", action="store_true", help="draw collision geoms instead of visuals")
    parser.add_argument("--hand", default="human", help="a built-in hand (human, shadow) or a hand folder")
    args = parser.parse_args(argv)

    # MuJoCo fixes its rendering backend when it is first imported, and importing sim imports it:
    # the backend is chosen before anything else is imported
    backend, failures = find_gl_backend()
    if backend is None:
        print(
            "show_grasp: no offscreen OpenGL backend is available, nothing rendered.\n  "
            + "\n  ".join(failures)
            + "\nInstall EGL (apt-get install libegl1 libgl1-mesa-dri) or OSMesa (libosmesa6), "
            "or set MUJOCO_GL to a working backend.",
            file=sys.stderr,
        )
        return NO_GL_EXIT
    os.environ["MUJOCO_GL"] = backend
    if backend == "osmesa":
        os.environ.setdefault("PYOPENGL_PLATFORM", "osmesa")

    try:
        from sim.hand_contract import get_hand
        from sim.objects import get_object

        get_object(args.object)
        get_hand(args.hand)
        if (args.p is None) != (args.q is None):
            raise ValueError("p/q: give both --p and --q, or neither (then a fixture posture is used)")
        if args.p is not None:
            posture = {"obj_p_hand": args.p, "obj_q_hand": args.q, "grasp_type": args.grasp or "posture",
                       "synergy": "auto"}
        else:
            posture = load_fixture_posture(args.object, args.grasp, args.index, args.fixture)
    except ValueError as err:  # InputError, a bad object or hand, is one
        print(f"show_grasp: {err}", file=sys.stderr)
        return 2

    out = args.out or IMAGE_DIR / f"{args.object}_{posture['grasp_type']}.png"
    synergy = args.synergy or posture.get("synergy", "auto")
    render(args.object, posture["obj_p_hand"], posture["obj_q_hand"], synergy, out, width=args.width,
           height=args.height, azimuth=args.azimuth, elevation=args.elevation, distance=args.distance,
           collision=args.collision, hand=args.hand)
    print(f"wrote {out} ({backend}, synergy {synergy})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
