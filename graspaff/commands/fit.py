"""``graspaff fit DEMOS.npz --out MODEL.json``: model selection (or one combination) on demonstrations."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from graspaff.commands._args import Formatter, csv_floats, csv_ints


def add_parser(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    p = subparsers.add_parser(
        "fit",
        help="fit an affordance model to demonstrations",
        description="Draw train / validation A / validation B without replacement from the "
        "demonstrations (sizes --draw), then either select the number and kinds of components by ICL "
        "(default, SPEC §3) or, with --n-watson and --n-girdle, fit that one combination (the attempt "
        "with the best ICL on validation A is kept). Writes the model JSON and, when selecting, the "
        "combination table beside it (MODEL.table.json).",
        formatter_class=Formatter,
    )
    p.add_argument("demos", type=Path, help="demonstrations NPZ (graspaff demonstrate)")
    p.add_argument("--out", type=Path, required=True, help="model JSON to write")
    p.add_argument("--offset", choices=("learned", "fixed"), default="learned",
                   help="learned per-component offset or the fixed hand-measured one")
    p.add_argument("--fixed-offset", type=csv_floats, default=None, metavar="X,Y,Z",
                   help="hand-frame offset in metres (default: the demonstrations' fixed_offset)")
    p.add_argument("--n-watson", type=int, default=None, help="fit this many Watson components (no selection)")
    p.add_argument("--n-girdle", type=int, default=None, help="fit this many girdle components (no selection)")
    p.add_argument("--max-components", type=int, default=None,
                   help="selection bound B (default: the object's, 5 hammer, 10 others)")
    p.add_argument("--attempts", type=int, default=60, help="EM attempts per combination")
    p.add_argument("--steps", type=int, default=20, help="EM steps per attempt")
    p.add_argument("--zeta", type=float, default=4.0, help="ICL penalty factor")
    p.add_argument("--draw", type=csv_ints, default="1000,250,250", metavar="TRAIN,VAL_A,VAL_B",
                   help="sizes drawn without replacement")
    p.add_argument("--seed", type=int, default=0, help="seed of the draw and the EM attempts")
    p.set_defaults(func=run)
    return p


def run(args: argparse.Namespace) -> int:
    from graspaff.experiment import draw_indices, load_demonstrations
    from graspaff.mixture import AffordanceMixture
    from graspaff.selection import select_model
    from sim.objects import get_object

    if not args.demos.is_file():
        raise ValueError(f"demos: no such file {args.demos}")
    if (args.n_watson is None) != (args.n_girdle is None):
        raise ValueError("n_watson, n_girdle: give both or neither")
    if len(args.draw) != 3 or min(args.draw) < 1:
        raise ValueError(f"draw: need three sizes >= 1 (train, val_a, val_b), got {args.draw}")
    for flag in ("attempts", "steps"):
        if getattr(args, flag) < 1:
            raise ValueError(f"{flag}: must be >= 1, got {getattr(args, flag)}")
    demos = load_demonstrations(args.demos)
    n = demos.labels.shape[0]
    idx = draw_indices(n, args.draw, np.random.SeedSequence([args.seed, 0]).generate_state(1)[0])
    sets = {k: (demos.obj_p_hand[v], demos.obj_q_hand[v]) for k, v in idx.items()}
    offset = demos.fixed_offset if args.fixed_offset is None else args.fixed_offset
    if len(offset) != 3:
        raise ValueError(f"fixed_offset: need three numbers, got {args.fixed_offset}")
    params = dict(offset=args.offset, fixed_offset=np.asarray(offset, dtype=float), n_init=args.attempts,
                  max_iter=args.steps, zeta=args.zeta)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    if args.n_watson is not None:
        model = AffordanceMixture(args.n_watson, args.n_girdle, random_state=args.seed, **params)
        model.fit(*sets["train"], validation=sets["val_a"])
        print(f"fitted {args.n_watson} Watson + {args.n_girdle} girdle; ICL on validation A "
              f"{model.icl(*sets['val_a']):.1f}")
    else:
        bound = args.max_components or get_object(demos.object_name).max_components
        model, table = select_model(sets["train"], sets["val_a"], sets["val_b"], bound,
                                    random_state=args.seed, **params)
        rows = [r.to_dict() for r in table]
        table_path = args.out.with_suffix(".table.json")
        table_path.write_text(json.dumps(rows, indent=1) + "\n")
        print(f"{'n_watson':>8} {'n_girdle':>8} {'ICL val A':>12} {'ICL val B':>12}")
        for r in rows:
            print(f"{r['n_watson']:>8} {r['n_girdle']:>8} {r['icl_val_a']:>12.1f} {r['icl_val_b']:>12.1f}")
        print(f"chosen: {model.n_watson} Watson + {model.n_girdle} girdle (table: {table_path})")
    model.save(args.out)
    for j, (kind, w, mu, s) in enumerate(zip(model.kinds_, model.weights_, model.means_, model.offsets_)):
        print(f"  component {j}: {kind:6s} weight {w:.3f} centroid {np.round(mu, 4).tolist()} "
              f"offset {np.round(s, 4).tolist()} kappa {model.orientations_[j].kappa:.1f}")
    print(args.out)
    return 0
