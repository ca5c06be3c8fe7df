"""``graspaff fit DEMOS.npz --out MODEL.json``: model selection (or one combination) on demonstrations."""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from graspaff.mixture import OFFSET_MODES
from graspaff.pipeline.arguments import csv_floats, csv_ints
from graspaff.pipeline.commands._args import add_command, check_at_least
from graspaff.pipeline.defaults import estimator_default
from graspaff.files import atomic_write_json, check_output_file

NAME = "fit"
HELP = "fit an affordance model to demonstrations"


def add_parser(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    from graspaff.pipeline.config import DEFAULT_DRAW

    p = add_command(subparsers, NAME, HELP, run, description="Draw train / validation A / validation B "
                    "without replacement from the demonstrations (sizes --draw), then either select the "
                    "number and kinds of components by ICL (default, docs/spec.md §3) or, with --n-watson and "
                    "--n-girdle, fit that one combination (the attempt with the best ICL on validation A is "
                    "kept). Writes the model JSON and, when selecting, the combination table beside it "
                    "(MODEL.table.json).")
    p.add_argument("demos", type=Path, help="demonstrations NPZ (graspaff demonstrate)")
    p.add_argument("--out", type=Path, required=True, help="model JSON to write")
    p.add_argument("--offset", choices=OFFSET_MODES, default=estimator_default("offset"),
                   help="learned per-component offset or the fixed hand-measured one")
    p.add_argument("--fixed-offset", type=csv_floats, default=None, metavar="X,Y,Z",
                   help="hand-frame offset in metres (default: the demonstrations' fixed_offset)")
    p.add_argument("--n-watson", type=int, default=None, help="fit this many Watson components (no selection)")
    p.add_argument("--n-girdle", type=int, default=None, help="fit this many girdle components (no selection)")
    p.add_argument("--max-components", type=int, default=None,
                   help="selection bound B (default: the object's, 5 hammer, 10 others)")
    p.add_argument("--attempts", type=int, default=estimator_default("n_init"), help="EM attempts per combination")
    p.add_argument("--steps", type=int, default=estimator_default("max_iter"), help="EM steps per attempt")
    p.add_argument("--zeta", type=float, default=estimator_default("zeta"), help="ICL penalty factor")
    p.add_argument("--draw", type=csv_ints, default=",".join(map(str, DEFAULT_DRAW[:3])), metavar="TRAIN,VAL_A,VAL_B",
                   help="sizes drawn without replacement")
    p.add_argument("--seed", type=int, default=0, help="seed of the draw and the EM attempts")
    return p


def run(args: argparse.Namespace) -> int:
    from graspaff.exceptions import InputError
    from graspaff.pipeline.registry import load_demonstrations
    from graspaff.pipeline.seeds import draw_indices
    from graspaff.mixture import AffordanceMixture
    from graspaff.selection import select_model
    from sim.objects import get_object

    if (args.n_watson is None) != (args.n_girdle is None):
        raise InputError("give both or neither", field="n_watson, n_girdle")
    check_at_least(args, 0, "n_watson", "n_girdle", "zeta", "seed")
    check_at_least(args, 1, "max_components", "attempts", "steps")
    if args.n_watson is not None and args.n_watson + args.n_girdle < 1:
        raise InputError(f"need at least one component, got {args.n_watson} + {args.n_girdle}",
                         field="n_watson, n_girdle")
    if len(args.draw) != 3 or min(args.draw) < 1:
        raise InputError(f"need three sizes >= 1 (train, val_a, val_b), got {args.draw}", field="draw")
    if args.fixed_offset is not None and len(args.fixed_offset) != 3:
        raise InputError(f"need three numbers, got {args.fixed_offset}", field="fixed_offset")
    table_path = args.out.with_suffix(".table.json")
    check_output_file(args.out, "out")
    if args.n_watson is None:
        check_output_file(table_path, "out")
    demos = load_demonstrations(args.demos)
    n = demos.labels.shape[0]
    if sum(args.draw) > n:
        raise InputError(f"{sum(args.draw)} samples requested from {args.demos}, which holds {n}", field="draw")
    if args.n_watson is not None:
        most = args.n_watson + args.n_girdle
    else:
        most = args.max_components if args.max_components is not None else get_object(demos.object_name).max_components
    if args.draw[0] < most:
        raise InputError(f"a training draw of {args.draw[0]} cannot fit {most} components", field="draw")
    idx = draw_indices(n, args.draw, np.random.SeedSequence([args.seed, 0]).generate_state(1)[0])
    sets = {k: (demos.obj_p_hand[v], demos.obj_q_hand[v]) for k, v in idx.items()}
    offset = demos.fixed_offset if args.fixed_offset is None else args.fixed_offset
    params = dict(offset=args.offset, fixed_offset=np.asarray(offset, dtype=float), n_init=args.attempts,
                  max_iter=args.steps, zeta=args.zeta)
    if args.n_watson is not None:
        model = AffordanceMixture(args.n_watson, args.n_girdle, random_state=args.seed, **params)
        model.fit(*sets["train"], validation=sets["val_a"])
        print(f"fitted {args.n_watson} Watson + {args.n_girdle} girdle; ICL on validation A "
              f"{model.icl(*sets['val_a']):.1f}")
    else:
        model, table = select_model(sets["train"], sets["val_a"], sets["val_b"], most,
                                    random_state=args.seed, **params)
        rows = [r.to_dict() for r in table]
        atomic_write_json(table_path, rows)
        print(f"{'n_watson':>8} {'n_girdle':>8} {'ICL val A':>12} {'ICL val B':>12}")
        for r in rows:
            print(f"{r['n_watson']:>8} {r['n_girdle']:>8} {r['icl_val_a']:>12.1f} {r['icl_val_b']:>12.1f}")
        print(f"chosen: {model.n_watson} Watson + {model.n_girdle} girdle (table: {table_path})")
    model.save(args.out, object_name=demos.object_name)
    for j, (kind, w, mu, s) in enumerate(zip(model.kinds_, model.weights_, model.means_, model.offsets_)):
        print(f"  component {j}: {kind:6s} weight {w:.3f} centroid {np.round(mu, 4).tolist()} "
              f"offset {np.round(s, 4).tolist()} kappa {model.orientations_[j].kappa:.1f}")
    print(args.out)
    return 0
