"""Every bad input of docs/bad_inputs.md: refused with one line naming file, field and fault.

Each case builds one bad input (an argument, a file, an experiment folder) from small valid
artefacts, feeds it through the CLI in-process (``graspaff.pipeline.cli.main``) or the API, and checks
the message: one line, exit status 2 on the CLI, the expected words, nothing half-written.
``docs/bad_inputs.md`` is this list's output, and a test keeps the two equal; rewrite it with

    .venv/bin/python tests/pipeline/test_bad_inputs.py > docs/bad_inputs.md
"""

from __future__ import annotations

import io
import json
import re
import shutil
import sys
import tempfile
import zipfile
from contextlib import redirect_stderr, redirect_stdout
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np
import pytest

from graspaff.pipeline.cli import main
from graspaff.exceptions import InputError
from graspaff.provenance import code_version, format_versions, library_versions

DOC = Path(__file__).resolve().parents[2] / "docs" / "bad_inputs.md"
#: Sizes of the artefacts every case starts from (no physics anywhere).
TINY_EXPERIMENT = ["--objects", "hammer", "--runs", "1", "--attempts", "2", "--steps", "3", "--max-components",
                   "1", "--samples-back", "0", "--n-per-type", "30", "--draw", "24,8,8,12", "--seed", "3",
                   "--executor", "serial", "--quiet"]


@dataclass
class Ctx:
    """Valid artefacts (under ``base``) and a fresh folder ``case`` for one case's files."""

    root: Path
    base: Path
    case: Path
    demos: Path
    spoon: Path
    model: Path
    log: Path

    def experiment(self) -> Path:
        """A fresh copy of a finished tiny experiment folder."""
        dst = self.case / "exp"
        shutil.copytree(self.base / "exp", dst)
        return dst

    def model_dict(self) -> dict:
        return json.loads(self.model.read_text())

    def write_model(self, d: dict | str) -> Path:
        path = self.case / "model.json"
        path.write_text(d if isinstance(d, str) else json.dumps(d))
        return path

    def npz_members(self) -> dict[str, np.ndarray]:
        with np.load(self.demos, allow_pickle=False) as z:
            return {k: z[k] for k in z.files}

    def write_npz(self, members: dict[str, np.ndarray], **changes) -> Path:
        path = self.case / "demos.npz"
        np.savez(path, **{**members, **changes})
        return path

    def log_lines(self) -> list[str]:
        return self.log.read_text().splitlines()

    def write_log(self, lines: list[str]) -> Path:
        path = self.case / "s.log"
        path.write_text("\n".join(lines) + "\n")
        return path


def build(root: Path) -> Ctx:
    """Write the valid artefacts: hammer and spoon demonstrations, a hammer model, a log, an experiment."""
    base = root / "base"
    base.mkdir(parents=True)
    quiet = io.StringIO()
    with redirect_stdout(quiet):
        assert main(["demonstrate", "--object", "hammer", "--out", str(base / "hammer.npz"), "--n-per-type", "30",
                     "--log", str(base / "hammer.log")]) == 0
        assert main(["demonstrate", "--object", "spoon", "--out", str(base / "spoon.npz"), "--n-per-type", "30"]) == 0
        assert main(["fit", str(base / "hammer.npz"), "--out", str(base / "hammer.json"), "--n-watson", "1",
                     "--n-girdle", "1", "--attempts", "2", "--steps", "3", "--draw", "30,10,10"]) == 0
        assert main(["experiment", *TINY_EXPERIMENT, "--out", str(base / "exp")]) == 0
    return Ctx(root=root, base=base, case=root / "case", demos=base / "hammer.npz", spoon=base / "spoon.npz",
               model=base / "hammer.json", log=base / "hammer.log")


def cli_error(argv: list[str]) -> str:
    """Run the CLI; it must exit 2 with exactly one ``graspaff <cmd>: error:`` line on stderr."""
    err = io.StringIO()
    with redirect_stderr(err), redirect_stdout(io.StringIO()), pytest.raises(SystemExit) as exc:
        main([str(a) for a in argv])
    assert exc.value.code == 2, err.getvalue()
    lines = err.getvalue().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"graspaff {argv[0]}: error: "), err.getvalue()
    return lines[0]


def api_error(fn: Callable[[], object], kind: type[Exception] = InputError) -> str:
    """Call ``fn``; it must raise ``kind`` (a subclass of ``ValueError``) with a one-line message."""
    with pytest.raises(kind) as exc:
        fn()
    text = str(exc.value)
    assert "\n" not in text
    return text


CASES: list[tuple[str, str, str, Callable[[Ctx], str]]] = []


def case(name: str, what: str, expect: str):
    """Register a case: id, the bad input in words, a regex its message must match."""

    def register(fn: Callable[[Ctx], str]) -> Callable[[Ctx], str]:
        CASES.append((name, what, expect, fn))
        return fn

    return register


def cli_case(name: str, what: str, expect: str, argv: Callable[[Ctx], list]) -> None:
    """Register a case that is one command line (built from the context)."""
    case(name, what, expect)(lambda c: cli_error(argv(c)))


# --------------------------------------------------------------------------- arguments


@case("experiment-negative-seed", "`experiment --seed -5`", r"seed: must be an integer >= 0, got -5")
def _(c):
    out = c.case / "exp"
    msg = cli_error(["experiment", *TINY_EXPERIMENT, "--seed", "-5", "--out", out])
    assert not out.exists()  # no config.json: the corrected rerun is not refused
    with redirect_stdout(io.StringIO()):
        assert main(["experiment", *TINY_EXPERIMENT, "--out", str(out)]) == 0
    return msg


cli_case("experiment-workers-0", "`experiment --workers 0`", r"workers: must be an integer >= 1",
         lambda c: ["experiment", *TINY_EXPERIMENT, "--workers", "0", "--out", c.case / "exp"])


cli_case("experiment-executor", "`experiment --executor dask`", r"executor: unknown executor 'dask'",
         lambda c: ["experiment", *TINY_EXPERIMENT, "--executor", "dask", "--out", c.case / "exp"])


cli_case("experiment-algorithm", "`experiment --algorithms learned,best`",
         r"algorithms: unknown 'best'; choose from \['learned', 'fixed', 'fixed-best'\]",
         lambda c: ["experiment", *TINY_EXPERIMENT, "--algorithms", "learned,best", "--out", c.case / "exp"])

cli_case("experiment-zeta-nan", "`experiment --zeta nan`", r"zeta: must be finite",
         lambda c: ["experiment", *TINY_EXPERIMENT, "--zeta", "nan", "--out", c.case / "exp"])


cli_case("experiment-max-components-0", "`experiment --max-components 0`", r"max_components: must be >= 1",
         lambda c: ["experiment", *TINY_EXPERIMENT, "--max-components", "0", "--out", c.case / "exp"])


cli_case("experiment-race-keep-0", "`experiment --race 3,0`",
         r"race: must be \(steps, keep\), two integers >= 1, or None \(--race off: the exact selection\), got \(3, 0\)",
         lambda c: ["experiment", *TINY_EXPERIMENT, "--race", "3,0", "--out", c.case / "exp"])
cli_case("experiment-sequential-batch-0", "`experiment --sequential 300,0`",
         r"sequential: must be \(first, batch\), two integers >= 1, or None \(--sequential off: every sampled-back "
         r"posture simulated\), got \(300, 0\)",
         lambda c: ["experiment", *TINY_EXPERIMENT, "--sequential", "300,0", "--out", c.case / "exp"])


@case("fit-max-components-0", "`fit --max-components 0` (was: exit 0, B = 5)", r"max_components: must be >= 1")
def _(c):
    out = c.case / "m.json"
    msg = cli_error(["fit", c.demos, "--out", out, "--max-components", "0"])
    assert not out.exists()
    return msg


cli_case("fit-attempts-0", "`fit --attempts 0`", r"attempts: must be >= 1, got 0",
         lambda c: ["fit", c.demos, "--out", c.case / "m.json", "--attempts", "0"])


cli_case("fit-zeta-negative", "`fit --zeta -1`", r"zeta: must be >= 0",
         lambda c: ["fit", c.demos, "--out", c.case / "m.json", "--zeta", "-1"])


cli_case("fit-one-kind-count", "`fit --n-watson 1` without `--n-girdle`", r"n_watson, n_girdle: give both",
         lambda c: ["fit", c.demos, "--out", c.case / "m.json", "--n-watson", "1"])


cli_case("fit-no-components", "`fit --n-watson 0 --n-girdle 0`", r"need at least one component",
         lambda c: ["fit", c.demos, "--out", c.case / "m.json", "--n-watson", "0", "--n-girdle", "0"])


cli_case("fit-draw-too-large", "`fit --draw 5000,250,250` on 60 demonstrations", r"draw: 5500 samples requested",
         lambda c: ["fit", c.demos, "--out", c.case / "m.json", "--draw", "5000,250,250"])


cli_case("fit-train-draw-too-small", "`fit --draw 1,5,5` (was: ValueError traceback)",
         r"draw: a training draw of 1 cannot fit 5 components",
         lambda c: ["fit", c.demos, "--out", c.case / "m.json", "--draw", "1,5,5"])
cli_case("experiment-train-draw-too-small", "`experiment --draw 1,8,8,12` (was: config.json written, then a traceback)",
         r"draw: a training draw of 1 cannot fit the 2 components of 'hammer'",
         lambda c: ["experiment", *TINY_EXPERIMENT, "--draw", "1,8,8,12", "--max-components", "2",
                    "--out", c.case / "exp"])
cli_case("fit-fixed-offset-2", "`fit --fixed-offset 0.01,0.02`", r"fixed_offset: need three numbers",
         lambda c: ["fit", c.demos, "--out", c.case / "m.json", "--fixed-offset", "0.01,0.02"])


cli_case("evaluate-samples-0", "`evaluate --samples 0`", r"samples: must be >= 1, got 0",
         lambda c: ["evaluate", c.model, "--object", "hammer", "--samples", "0"])


cli_case("evaluate-unknown-object", "`evaluate --object teapot`", r"object_name: unknown object 'teapot'",
         lambda c: ["evaluate", c.model, "--object", "teapot"])


cli_case("evaluate-synergy", "`evaluate --synergy grip`", r"synergy: unknown closing strategy 'grip'",
         lambda c: ["evaluate", c.model, "--object", "hammer", "--synergy", "grip"])


cli_case("evaluate-threads-0", "`evaluate --threads 0`", r"threads: must be >= 1",
         lambda c: ["evaluate", c.model, "--object", "hammer", "--threads", "0"])


def _hand_folder(c: Ctx, edit: Callable[[dict], None]) -> Path:
    """A hand folder under ``case``: the human hand's hand.json, its ``model`` the absolute path of
    the human hand's MJCF, changed by ``edit``."""
    from sim.hand_contract import HAND_FILE, HANDS

    d = json.loads((HANDS["human"] / HAND_FILE).read_text())
    d["model"] = str((HANDS["human"] / d["model"]).resolve())
    edit(d)
    folder = c.case / "hand"
    folder.mkdir()
    (folder / HAND_FILE).write_text(json.dumps(d, indent=2))
    return folder


def _hand_error(c: Ctx, hand: Path | str) -> str:
    """``evaluate --hand HAND``: refused, and nothing written."""
    out = c.case / "eval.json"
    msg = cli_error(["evaluate", c.model, "--object", "hammer", "--samples", "1", "--hand", hand, "--out", out])
    assert not out.exists()
    return msg


@case("evaluate-hand-unknown", "`evaluate --hand robot`",
      r"^graspaff evaluate: error: hand: unknown hand 'robot'; known hands: human, shadow, or a hand folder")
def _(c):
    return _hand_error(c, "robot")


@case("evaluate-hand-not-a-hand-folder", "`evaluate --hand DIR` (a folder without hand.json)",
      r"<tmp>/case/robot: hand: is a folder but not a hand folder \(no hand.json")
def _(c):
    (c.case / "robot").mkdir()
    (c.case / "robot" / "hand.xml").write_text("<mujoco/>")
    return _hand_error(c, c.case / "robot")


@case("evaluate-hand-missing-field", "`evaluate --hand DIR` (its hand.json lacks `frame_site`)",
      r"<tmp>/case/hand/hand.json: frame_site: missing$")
def _(c):
    return _hand_error(c, _hand_folder(c, lambda d: d.pop("frame_site")))


@case("evaluate-hand-no-model", "`evaluate --hand DIR/hand.json` (its `model` file is missing)",
      r"<tmp>/case/hand/hand.json: model: no MJCF file at <tmp>/case/hand/missing.xml$")
def _(c):
    return _hand_error(c, _hand_folder(c, lambda d: d.__setitem__("model", "missing.xml")) / "hand.json")


@case("evaluate-hand-actuator", "`evaluate --hand DIR` (hand.json names an actuator the MJCF lacks: refused "
      "when the scene is built)", r"<tmp>/case/hand/hand.json: actuators: no actuator 'index_twist' in hand.xml$")
def _(c):
    def rename(d: dict) -> None:
        d["actuators"][d["actuators"].index("index_abd")] = "index_twist"

    return _hand_error(c, _hand_folder(c, rename))


cli_case("demonstrate-n-per-type-0", "`demonstrate --n-per-type 0`", r"n_per_type: must be >= 1",
         lambda c: ["demonstrate", "--object", "hammer", "--out", c.case / "d.npz", "--n-per-type", "0"])


cli_case("demonstrate-negative-seed", "`demonstrate --seed -1`", r"seed: must be >= 0",
         lambda c: ["demonstrate", "--object", "hammer", "--out", c.case / "d.npz", "--seed", "-1"])


cli_case("tworings-n-0", "`tworings --n-per-ring 0`", r"n_per_ring: must be >= 1",
         lambda c: ["tworings", "--n-per-ring", "0"])


# --------------------------------------------------------------------------- output locations


@case("fit-out-under-file", "`fit --out FILE/m.json` (FILE a regular file)", r"out: .* is a file, not a folder")
def _(c):
    (c.case / "plain").write_text("x")
    return cli_error(["fit", c.demos, "--out", c.case / "plain" / "m.json"])


cli_case("fit-out-unwritable", "`fit --out /sys/graspaff/m.json` (read-only place)", r"out: .* is not writable",
         lambda c: ["fit", c.demos, "--out", "/sys/graspaff/m.json"])


cli_case("evaluate-out-folder", "`evaluate --out DIR` (an existing folder)", r"out: .* is a folder, expected a file",
         lambda c: ["evaluate", c.model, "--object", "hammer", "--out", c.case])


@case("experiment-out-file", "`experiment --out FILE` (a regular file)", r"out: .* exists and is not a folder")
def _(c):
    (c.case / "plain").write_text("x")
    return cli_error(["experiment", *TINY_EXPERIMENT, "--out", c.case / "plain"])


@case("experiment-cache-dir-file", "`experiment --cache-dir FILE` (a regular file)",
      r"cache_dir: .* exists and is not a folder")
def _(c):
    (c.case / "plain").write_text("x")
    out = c.case / "exp"
    msg = cli_error(["experiment", *TINY_EXPERIMENT, "--cache-dir", c.case / "plain", "--out", out])
    assert not out.exists()
    return msg


@case("experiment-edited-cache-entry", "a number of a bounds cache entry edited, then a new experiment",
      r"cache/bounds/hammer-<key>.json: sha256: the value does not match its checksum")
def _(c):
    cache = c.case / "cache"
    with redirect_stdout(io.StringIO()):
        assert main(["experiment", *TINY_EXPERIMENT, "--samples-back", "3", "--cache-dir", str(cache),
                     "--out", str(c.case / "a")]) == 0
    (entry,) = (cache / "bounds").glob("hammer-*.json")
    e = json.loads(entry.read_text())
    e["value"]["floor"]["successes"] += 1
    entry.write_text(json.dumps(e))
    return cli_error(["experiment", *TINY_EXPERIMENT, "--samples-back", "3", "--cache-dir", cache, "--out", c.case / "b"])


@case("demonstrate-log-unwritable", "`demonstrate --log FILE/x.log` (was: NPZ written, then a traceback)",
      r"log: .* is a file, not a folder")
def _(c):
    (c.case / "plain").write_text("x")
    out = c.case / "d.npz"
    msg = cli_error(["demonstrate", "--object", "hammer", "--out", out, "--n-per-type", "5",
                     "--log", c.case / "plain" / "x.log"])
    assert not out.exists()
    return msg


@case("report-out-under-file", "`report DIR --out FILE/rep`", r"out: .* is a file, not a folder")
def _(c):
    (c.case / "plain").write_text("x")
    return cli_error(["report", c.experiment(), "--out", c.case / "plain" / "rep"])


@case("report-several-without-out", "`report DIR DIR2` without `--out`",
      r"out: several folders make one report: give its folder with --out")
def _(c):
    exp = c.experiment()
    return cli_error(["report", exp, exp])


@case("report-object-in-two", "`report DIR DIR --out R`: the same object's results in both folders",
      r"results_dir: 'hammer' has results in both .* and .*: a report takes each object from one folder")
def _(c):
    exp = c.experiment()
    shutil.copytree(exp, c.case / "exp2")
    return cli_error(["report", exp, c.case / "exp2", "--out", c.case / "rep"])


# --------------------------------------------------------------------------- model JSON


def _tampered_model(c: Ctx, edit: Callable[[dict], None], object_name: str = "hammer") -> str:
    d = c.model_dict()
    edit(d)
    return cli_error(["evaluate", c.write_model(d), "--object", object_name, "--samples", "1"])


@case("model-non-psd", "model: a covariance with a negative eigenvalue (was: numpy RuntimeWarning)",
      r"fitted.covariances: component 0 is not positive definite")
def _(c):
    return _tampered_model(c, lambda d: d["fitted"]["covariances"].__setitem__(
        0, [[1e-4, 0.0, 0.0], [0.0, 1e-4, 0.0], [0.0, 0.0, -1e-4]]))


@case("model-asymmetric", "model: an asymmetric covariance", r"fitted.covariances: component 1 is not symmetric")
def _(c):
    return _tampered_model(c, lambda d: d["fitted"]["covariances"][1][0].__setitem__(1, 1e-3))


@case("model-weights-5-5", "model: weights `[5, 5]` (was: accepted)", r"fitted.weights: must be 2 non-negative numbers summing to 1")
def _(c):
    return _tampered_model(c, lambda d: d["fitted"].__setitem__("weights", [5, 5]))


@case("model-weight-negative", "model: weights `[1.5, -0.5]`", r"fitted.weights: must be 2 non-negative")
def _(c):
    return _tampered_model(c, lambda d: d["fitted"].__setitem__("weights", [1.5, -0.5]))


@case("model-kinds-edited", "model: `kinds` edited to `[girdle, watson]` (was: accepted)",
      r"fitted.kinds: must be \['watson', 'girdle'\]")
def _(c):
    return _tampered_model(c, lambda d: d["fitted"].__setitem__("kinds", ["girdle", "watson"]))


@case("model-orientation-kind", "model: a Watson density where `kinds` says girdle",
      r"fitted.orientations: component 1 must be a girdle density")
def _(c):
    return _tampered_model(c, lambda d: d["fitted"]["orientations"].__setitem__(1, d["fitted"]["orientations"][0]))


@case("model-means-one-row", "model: means cut to one row (was: IndexError traceback)",
      r"fitted.means: must have shape \(2, 3\), got \(1, 3\)")
def _(c):
    return _tampered_model(c, lambda d: d["fitted"].__setitem__("means", d["fitted"]["means"][:1]))


@case("model-huge-covariance", "model: a covariance of 1e300 m² (was: accepted, postures sampled kilometres away)",
      r"fitted.covariances: component 0 has a standard deviation beyond 10 m")
def _(c):
    return _tampered_model(c, lambda d: d["fitted"]["covariances"].__setitem__(0, (1e300 * np.eye(3)).tolist()))


@case("model-orientation-missing-plane", "model: a girdle density without its `plane`",
      r"fitted.orientations: component 1: missing 'plane'")
def _(c):
    return _tampered_model(c, lambda d: d["fitted"]["orientations"][1].pop("plane"))


@case("model-null-offset", "model: a `null` in the offsets", r"fitted.offsets: holds NaN or inf")
def _(c):
    return _tampered_model(c, lambda d: d["fitted"]["offsets"][0].__setitem__(2, None))


@case("model-nan-constant", "model: a bare `NaN` (not strict JSON)", r"not valid JSON \(NaN is not strict JSON\)")
def _(c):
    text = c.model.read_text().replace('"weights": [', '"weights": [NaN, ', 1)
    return cli_error(["evaluate", c.write_model(text), "--object", "hammer"])


@case("model-truncated", "model: the file cut in half", r"model.json: not valid JSON")
def _(c):
    text = c.model.read_text()
    return cli_error(["evaluate", c.write_model(text[: len(text) // 2]), "--object", "hammer"])


cli_case("model-missing", "model: no such file", r"model.json: no such file",
         lambda c: ["evaluate", c.case / "model.json", "--object", "hammer"])


@case("model-version-4", "model: format version 4", r"version: version 4 is unknown")
def _(c):
    return _tampered_model(c, lambda d: d.__setitem__("version", 4))


@case("model-scale-negative", "model: `fitted.scale` -1", r"fitted.scale: must be a positive length, got -1.0")
def _(c):
    return _tampered_model(c, lambda d: d["fitted"].__setitem__("scale", -1))


@case("model-bad-params", "model: `params.n_watson = -1`", r"params: n_watson must be a non-negative int")
def _(c):
    return _tampered_model(c, lambda d: d["params"].__setitem__("n_watson", -1))


@case("model-unknown-param", "model: an unknown parameter `colour`", r"params: unknown parameters \['colour'\]")
def _(c):
    return _tampered_model(c, lambda d: d["params"].__setitem__("colour", "red"))


@case("model-history-length", "model: `ell_history` shorter than `n_iter`",
      r"fitted.ell_history: must be a list of 3 numbers")
def _(c):
    return _tampered_model(c, lambda d: d["fitted"].__setitem__("ell_history", [1.0]))


@case("model-unfitted", "model: no `fitted` part (was: NotFittedError traceback)",
      r"fitted: missing: the model was never fitted")
def _(c):
    return _tampered_model(c, lambda d: d.pop("fitted"))


cli_case("model-other-object", "a hammer model evaluated with `--object spoon` (was: ran)",
      r"object: the model was learned for 'hammer', not 'spoon'",
         lambda c: ["evaluate", c.model, "--object", "spoon", "--samples", "1"])


@case("model-v1-no-object", "a format-1 model (no object name) evaluated with `--object hammer`",
      r"object: format version 1 records no object")
def _(c):
    def v1(d):
        d["version"] = 1
        del d["object"], d["versions"]

    return _tampered_model(c, v1)


# --------------------------------------------------------------------------- demonstrations NPZ


def _fit_error(path: Path, c: Ctx) -> str:
    out = c.case / "m.json"
    msg = cli_error(["fit", path, "--out", out, "--draw", "10,5,5", "--max-components", "1"])
    assert not out.exists()
    return msg


@case("npz-empty", "NPZ: an empty file (was: EOFError traceback)", r"demos.npz: is empty")
def _(c):
    (c.case / "demos.npz").write_bytes(b"")
    return _fit_error(c.case / "demos.npz", c)


@case("npz-text", "NPZ: a text file named `.npz` (was: reported as pickled data)",
      r"demos.npz: is not an NPZ \(zip\) archive \(it starts with b'hell'\)")
def _(c):
    (c.case / "demos.npz").write_text("hello, I am text")
    return _fit_error(c.case / "demos.npz", c)


@case("npz-truncated", "NPZ: cut in half (was: BadZipFile traceback)", r"demos.npz: is not a readable NPZ archive")
def _(c):
    data = c.demos.read_bytes()
    (c.case / "demos.npz").write_bytes(data[: len(data) // 2])
    return _fit_error(c.case / "demos.npz", c)


@case("npz-corrupt-member", "NPZ: bytes of one member flipped (CRC error)", r"demos.npz: obj_p_hand: cannot be read")
def _(c):
    path = c.write_npz(c.npz_members())
    with zipfile.ZipFile(path) as zf:
        info = zf.getinfo("obj_p_hand.npy")
    data = bytearray(path.read_bytes())
    start = info.header_offset + 30 + len(info.filename) + len(info.extra) + 200
    data[start:start + 16] = bytes(16)
    path.write_bytes(bytes(data))
    return _fit_error(path, c)


@case("npz-missing-member", "NPZ: `labels` missing", r"is not a demonstrations file \(missing \['labels'\]\)")
def _(c):
    m = c.npz_members()
    del m["labels"]
    return _fit_error(c.write_npz(m), c)


def npz_case(name: str, what: str, expect: str, change: Callable[[dict], dict]) -> None:
    """Register a case: the demonstrations with the members ``change(members)`` returns replaced, fitted."""
    case(name, what, expect)(lambda c: _fit_error(c.write_npz(c.npz_members(), **change(c.npz_members())), c))


def _with(array: np.ndarray, index, value) -> np.ndarray:
    out = array.copy()
    out[index] = value
    return out


npz_case("npz-bad-params", "NPZ: `params` not JSON (was: bare JSON error naming neither)",
         r"demos.npz: params: is not valid JSON", lambda m: {"params": np.array(["{seed: 0"])})
npz_case("npz-format", "NPZ: format tag `graspaff-demonstrations/9`", r"format: 'graspaff-demonstrations/9' is not a format",
         lambda m: {"format": np.array("graspaff-demonstrations/9")})
npz_case("npz-nan-position", "NPZ: a NaN in `obj_p_hand`", r"obj_p_hand contains NaN or inf in 1 row \(first: 4\)",
         lambda m: {"obj_p_hand": _with(m["obj_p_hand"], (4, 1), np.nan)})
npz_case("npz-huge-position", "NPZ: a hand position of 1e300 m", r"obj_p_hand: holds a coordinate of 1e\+300 m, beyond 10 m",
         lambda m: {"obj_p_hand": _with(m["obj_p_hand"], (2, 0), 1e300)})
npz_case("npz-non-unit-quaternion", "NPZ: a quaternion of norm 2", r"obj_q_hand must hold unit quaternions",
         lambda m: {"obj_q_hand": _with(m["obj_q_hand"], 0, 2 * m["obj_q_hand"][0])})
npz_case("npz-label-range", "NPZ: a label beyond the grasp types", r"labels: must index grasp_names \(0..1\)",
         lambda m: {"labels": _with(m["labels"], 0, 7)})
npz_case("npz-unknown-object", "NPZ: `object_name` `teapot`", r"demos.npz: object_name: unknown object 'teapot'",
         lambda m: {"object_name": np.array("teapot")})
npz_case("npz-string-labels", "NPZ: `labels` stored as strings", r"labels: must be numeric, got <U\d+",
         lambda m: {"labels": m["labels"].astype(str)})
npz_case("npz-object-array", "NPZ: a pickled object array as `time`", r"demos.npz: time: cannot be read \(ValueError",
         lambda m: {"time": np.array([None] * len(m["time"]), dtype=object)})


# --------------------------------------------------------------------------- tracker log


def _log_error(path: Path) -> str:
    from sim.teacher import read_log

    return api_error(lambda: read_log(path))


@case("log-mount-nan", "tracker log: `nan` in a mount (was: every posture NaN)", r"mount transform holds NaN or inf")
def _(c):
    lines = [re.sub(r"p_m \S+", "p_m nan", ln) if ln.startswith("# station 1") else ln for ln in c.log_lines()]
    return _log_error(c.write_log(lines))


@case("log-mount-far", "tracker log: a mount 5 m from the hand", r"mount position 5 m from the origin")
def _(c):
    lines = [re.sub(r"p_m \S+ \S+ \S+", "p_m 5 0 0", ln) if ln.startswith("# station 1") else ln
             for ln in c.log_lines()]
    return _log_error(c.write_log(lines))


@case("log-equal-times", "tracker log: every time stamp equal (was: accepted)",
      r"line \d+: time 0 s repeats station 1's previous record")
def _(c):
    lines = [ln if ln.startswith("#") else "0.000000 " + ln.split(maxsplit=1)[1] for ln in c.log_lines()]
    return _log_error(c.write_log(lines))


@case("log-huge-position", "tracker log: a position of 1e300 (was: accepted)", r"beyond the tracker's range")
def _(c):
    lines = c.log_lines()
    i = next(k for k, ln in enumerate(lines) if not ln.startswith("#")) + 3
    f = lines[i].split()
    f[2] = "1e300"
    lines[i] = " ".join(f)
    return _log_error(c.write_log(lines))


@case("log-version", "tracker log: header `graspaff tracker log 2`", r"tracker log version '2' is unknown")
def _(c):
    lines = ["# graspaff tracker log 2" if ln.startswith("# graspaff tracker log") else ln for ln in c.log_lines()]
    return _log_error(c.write_log(lines))


@case("log-no-data", "tracker log: header only", r"s.log: holds no data records")
def _(c):
    return _log_error(c.write_log([ln for ln in c.log_lines() if ln.startswith("#")]))


# --------------------------------------------------------------------------- experiment folders


@case("resume-no-config", "resume: `config.json` deleted, rerun with other `--seed`/`--attempts` (was: exit 0)",
      r"out: .* holds results.jsonl, demonstrations, models but no config.json")
def _(c):
    exp = c.experiment()
    (exp / "config.json").unlink()
    before = (exp / "results.jsonl").read_bytes()
    argv = ["experiment", *TINY_EXPERIMENT, "--out", exp, "--seed", "4", "--attempts", "3"]
    msg = cli_error(argv)
    assert (exp / "results.jsonl").read_bytes() == before and not (exp / "config.json").exists()
    return msg


def folder_case(name: str, what: str, expect: str, command: str, edit: Callable[[Ctx, Path], None]) -> None:
    """Register a case: a copy of the tiny experiment, ``edit(ctx, folder)``, then ``command`` on it
    (``experiment`` resumes it with its own arguments, ``report`` reports it)."""

    def run(c: Ctx) -> str:
        exp = c.experiment()
        edit(c, exp)
        return cli_error(["report", exp] if command == "report" else [command, *TINY_EXPERIMENT, "--out", exp])

    case(name, what, expect)(run)


def record_case(name: str, what: str, expect: str, command: str, edit: Callable[[dict], None]) -> None:
    """A :func:`folder_case` whose edit is ``edit(record)`` of the first results line."""

    def edit_first(c: Ctx, exp: Path) -> None:
        path = exp / "results.jsonl"
        recs = [json.loads(ln) for ln in path.read_text().splitlines()]
        edit(recs[0])
        path.write_text("".join(json.dumps(r) + "\n" for r in recs))

    folder_case(name, what, expect, command, edit_first)


def _prepend(name: str, text: str) -> Callable[[Ctx, Path], None]:
    """An edit that puts ``text`` before the first line of the folder's file ``name``."""
    return lambda c, exp: (exp / name).write_text(text + (exp / name).read_text())


def _edit_json(name: str, edit: Callable[[dict], None]) -> Callable[[Ctx, Path], None]:
    """An edit of the folder's JSON file ``name``."""

    def run(c: Ctx, exp: Path) -> None:
        d = json.loads((exp / name).read_text())
        edit(d)
        (exp / name).write_text(json.dumps(d))

    return run


def _remove_models(c: Ctx, exp: Path) -> None:
    for p in (exp / "models" / "hammer").glob("*.json"):
        p.unlink()


def _bad_bounds(c: Ctx, exp: Path, ceiling_groups: list | None = None) -> None:
    """A bounds file whose floor is a string, or (with ``ceiling_groups``) a valid floor and these
    per-type ceilings."""
    summary = {"success": 1, "ci": [0, 1], "reasons": {}}
    auto = summary if ceiling_groups is None else {**summary, "per_group": ceiling_groups}
    (exp / "bounds").mkdir()
    (exp / "bounds" / "hammer.json").write_text(json.dumps(
        {"object": "hammer", "grasp_names": ["precision", "power"], "ceiling_auto": auto, "ceiling_own": summary,
         "floor": "none" if ceiling_groups is None else summary}))


folder_case("resume-spoon-in-hammer-slot", "resume: the spoon's demonstrations copied into the hammer's cache "
            "slot (was: used, recorded as hammer)",
            r"hammer.npz: object_name: holds demonstrations of 'spoon', not 'hammer'", "experiment",
            lambda c, exp: shutil.copy(c.spoon, exp / "demonstrations" / "hammer.npz"))
folder_case("resume-foreign-demos", "resume: cached demonstrations of another seed", r"hammer.npz: params: seed is 0",
            "experiment", lambda c, exp: shutil.copy(c.demos, exp / "demonstrations" / "hammer.npz"))
folder_case("resume-corrupt-demos", "resume: the cached demonstrations overwritten with garbage (was: traceback)",
            r"hammer.npz: is not an NPZ \(zip\) archive", "experiment",
            lambda c, exp: (exp / "demonstrations" / "hammer.npz").write_bytes(b"\x00garbage"))
folder_case("resume-corrupt-invocations", "resume: a broken line in the middle of `invocations.jsonl`",
            r"invocations.jsonl: line 1: not valid JSON", "experiment", _prepend("invocations.jsonl", "{oops\n"))
folder_case("resume-corrupt-config", "resume: `config.json` cut short (was: traceback)", r"config.json: not valid JSON",
            "experiment", lambda c, exp: (exp / "config.json").write_text('{"fingerprint": {'))
folder_case("resume-other-versions", "resume: `config.json` made under other library versions",
            r"config.json: versions: made with mujoco 0.0.1, numpy 0.0.2, scipy 0.0.3, this run has ", "experiment",
            _edit_json("config.json", lambda d: d.__setitem__(
                "versions", {"mujoco": "0.0.1", "numpy": "0.0.2", "scipy": "0.0.3"})))
folder_case("resume-other-code", "resume: `config.json` made by another code version",
            r"config.json: code_version: made by code version 'v0'", "experiment",
            _edit_json("config.json", lambda d: d.__setitem__("code_version", "v0")))
record_case("resume-record-seed", "resume: a results line's seed edited",
            r"record 1 \(hammer, run 0, \w+\): record: seed is 99, this run has 3",
            "experiment", lambda r: r.__setitem__("seed", 99))
record_case("resume-record-params", "resume: a results line's `params.attempts` edited",
            r"record: params differ in \['attempts'\]: \[9\] here, this run has \[2\]",
            "experiment", lambda r: r["params"].__setitem__("attempts", 9))
record_case("resume-record-versions", "resume: a results line without library versions",
            r"record: versions: no library versions recorded", "experiment", lambda r: r.pop("versions"))
folder_case("resume-model-missing", "resume: a finished record's model file deleted", r"run000_\w+.json: no such file",
            "experiment", _remove_models)
folder_case("report-bad-line", "report: a results line `{\"a\": 1}` (was: KeyError: 'object')",
            r"results.jsonl: line 1: record: missing required fields \['object'", "report",
            _prepend("results.jsonl", '{"a": 1}\n'))
folder_case("report-torn-middle", "report: an unparsable results line before the last",
            r"results.jsonl: line 1: not valid JSON", "report", _prepend("results.jsonl", '{"object": \n'))
record_case("report-tpr-range", "report: a results line with `tpr` 1.5",
            r"line 1: tpr: must be a fraction in \[0, 1\] or null, got 1.5", "report", lambda r: r.__setitem__("tpr", 1.5))
record_case("report-model-path-escapes", "report: a results line whose `model_path` leaves the folder",
            r"model_path: must be a path inside the results folder", "report",
            lambda r: r.__setitem__("model_path", "../../etc/passwd"))
folder_case("report-bad-bounds", "report: a bounds file whose `floor` is a string",
            r"bounds/hammer.json: floor: must be a summary", "report", lambda c, exp: _bad_bounds(c, exp))
folder_case("report-bad-type-ceiling", "report: a bounds file whose per-type ceiling has success 2",
            r"hammer.json: ceiling_auto.per_group\[0\]: success must be in \[0, 1\] or null, got 2", "report",
            lambda c, exp: _bad_bounds(c, exp, ceiling_groups=[{"trials": 5, "success": 2, "ci": [0, 1]}]))
folder_case("report-bad-invocation", "report: an invocation line with `wall_s` a string",
            r"invocations.jsonl: line 1: wall_s", "report",
            lambda c, exp: (exp / "invocations.jsonl").write_text('{"wall_s": "long"}\n'))


@case("report-corrupt-model", "report: the representative run's model file cut short (was: figures written, "
      "then a traceback)", r"run000_learned.json: not valid JSON")
def _(c):
    exp = c.experiment()
    model = exp / "models" / "hammer" / "run000_learned.json"
    model.write_text(model.read_text()[:100])
    msg = cli_error(["report", exp])
    assert not (exp / "report").exists()
    return msg


record_case("report-bad-component", "report: a matched component without its `status`",
            r"match: is not a matching result \(TypeError: .*status", "report",
            lambda r: r["match"]["components"][0].pop("status"))


@case("report-not-folder", "`report FILE`", r"dir: .* is not a folder")
def _(c):
    (c.case / "plain").write_text("x")
    return cli_error(["report", c.case / "plain"])


# --------------------------------------------------------------------------- meshes (import-object)


def _box(c: Ctx, name: str, scale: float = 1.0, edit: Callable | None = None) -> Path:
    """A 5 x 3 x 12 cm box mesh (``edit``-ed in place first) written as ``case/<name>``."""
    import trimesh

    mesh = trimesh.creation.box((0.05, 0.03, 0.12))
    mesh.apply_scale(scale)
    if edit is not None:
        edit(mesh)
    path = c.case / name
    mesh.export(path)
    return path


def _import_error(path: Path, c: Ctx, *flags: str) -> str:
    out = c.case / "obj"
    msg = cli_error(["import-object", path, "--out", out, *(flags or ("--mass", "0.2"))])
    assert not out.exists()
    return msg


def _imported(c: Ctx) -> Path:
    """A valid object folder (the box, imported)."""
    with redirect_stdout(io.StringIO()):
        assert main(["import-object", str(_box(c, "block.stl")), "--mass", "0.2", "--out", str(c.case / "block")]) == 0
    return c.case / "block"


@case("mesh-missing", "`import-object` of a file that does not exist", r"nowhere.stl: mesh: no such file")
def _(c):
    return _import_error(c.case / "nowhere.stl", c)


@case("mesh-extension", "`import-object` of a `.fbx` file", r"mesh: unknown extension '.fbx'; give an OBJ, STL or PLY")
def _(c):
    (c.case / "m.fbx").write_text("x")
    return _import_error(c.case / "m.fbx", c)


@case("mesh-empty", "`import-object` of an empty STL file", r"empty.stl: mesh: holds no triangles")
def _(c):
    (c.case / "empty.stl").write_bytes(b"")
    return _import_error(c.case / "empty.stl", c)


@case("mesh-zero-volume", "`import-object` of a closed but flat mesh (a tetrahedron with its 4 corners in a plane)",
      r"flat.stl: mesh: has zero volume")
def _(c):
    import trimesh

    flat = trimesh.Trimesh([[0, 0, 0], [0.1, 0, 0], [0, 0.1, 0], [0.1, 0.1, 0]], [[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]],
                           process=False)
    flat.export(c.case / "flat.stl")
    return _import_error(c.case / "flat.stl", c)


cli_case("mesh-inside-out", "`import-object` of a mesh whose faces wind inward (no `--repair`)",
         r"inside_out.stl: mesh: is inside out \(volume -0.00018 m³.*--repair normals",
         lambda c: ["import-object", _box(c, "inside_out.stl", edit=lambda m: m.invert()), "--mass", "0.2",
                    "--out", c.case / "obj"])
cli_case("mesh-millimetres", "`import-object` of a mesh in millimetres (no `--scale`)",
         r"box_mm.stl: scale: largest extent 120 m \(scale 1\) is outside \[0.005, 2\] m .* millimetres needs scale 0.001",
         lambda c: ["import-object", _box(c, "box_mm.stl", scale=1000.0), "--mass", "0.2", "--out", c.case / "obj"])
cli_case("mesh-scale-absurd", "`import-object --scale 1e-6` (a 0.12 µm object)",
         r"scale: largest extent 1.2e-07 m \(scale 1e-06\) is outside",
         lambda c: ["import-object", _box(c, "box.stl"), "--mass", "0.2", "--scale", "1e-6", "--out", c.case / "obj"])
cli_case("mesh-open", "`import-object` of a mesh with a missing face (not watertight, no `--repair`)",
         r"open.stl: mesh: is not watertight .*--repair convex_hull",
         lambda c: ["import-object", _box(c, "open.stl", edit=lambda m: m.update_faces(np.arange(len(m.faces) - 1))),
                    "--mass", "0.2", "--out", c.case / "obj"])


@case("mesh-mass-0", "`import-object --mass 0`", r"mass: must be a positive number, got 0.0")
def _(c):
    return _import_error(_box(c, "box.stl"), c, "--mass", "0")


@case("mesh-mass-grams", "`import-object --mass 200` for a 180 cm³ box (grams given as kg)",
      r"box.stl: mass: 200 kg in 0.00018 m³ is a density of 1.11e\+06 kg/m³, outside \[1, 30000\]")
def _(c):
    return _import_error(_box(c, "box.stl"), c, "--mass", "200")


@case("mesh-name-built-in", "`import-object --name hammer`", r"name: 'hammer' is a built-in object")
def _(c):
    return _import_error(_box(c, "box.stl"), c, "--mass", "0.2", "--name", "hammer")


@case("mesh-out-not-empty", "`import-object --out DIR` (a folder holding a file)", r"out: exists and is not an empty folder")
def _(c):
    (c.case / "obj").mkdir()
    (c.case / "obj" / "x").write_text("x")
    msg = cli_error(["import-object", _box(c, "box.stl"), "--mass", "0.2", "--out", c.case / "obj"])
    assert [p.name for p in (c.case / "obj").iterdir()] == ["x"]
    return msg


@case("mesh-out-under-file", "`import-object --out FILE/obj` (FILE a regular file)", r"out: .* is a file, not a folder")
def _(c):
    (c.case / "plain").write_text("x")
    return cli_error(["import-object", _box(c, "box.stl"), "--mass", "0.2", "--out", c.case / "plain" / "obj"])


cli_case("object-folder-not", "`evaluate --object DIR` (a folder that is no object folder)",
         r"object: is a folder but not an object folder \(no object.json",
         lambda c: ["evaluate", c.model, "--object", c.case])
cli_case("object-folder-other-model", "a hammer model evaluated with `--object` an imported object's folder",
         r"object: the model was learned for 'hammer', not 'block'",
         lambda c: ["evaluate", c.model, "--object", _imported(c), "--samples", "1"])


@case("object-folder-edited-defaults", "an imported object's `common/defaults.xml` edited",
      r"common/defaults.xml: defaults: differs from the testbed's contact defaults")
def _(c):
    folder = _imported(c)
    path = folder / "common" / "defaults.xml"
    path.write_text(path.read_text().replace('friction="1.0 0.005 0.0001"', 'friction="2.0 0.005 0.0001"'))
    return cli_error(["evaluate", c.model, "--object", folder, "--samples", "1"])


cli_case("demonstrate-imported-object", "`demonstrate --object DIR` of an imported object (no grasp types)",
         r"object: <tmp>/case/block is an imported object: the teacher demonstrates the built-in objects only",
         lambda c: ["demonstrate", "--object", _imported(c), "--out", c.case / "d.npz"])


# --------------------------------------------------------------------------- API


@case("api-noise-string", "`demonstrate('hammer', noise='no')` (was: noise on)", r"noise: must be True or False, got 'no'")
def _(c):
    from sim.teacher import demonstrate

    return api_error(lambda: demonstrate("hammer", 5, noise="no"))


@case("api-synergy-none", "`evaluate_postures(..., synergy=None)` (was: TypeError)", r"synergy: must be a closing strategy")
def _(c):
    from sim.grasp_test import evaluate_postures

    return api_error(lambda: evaluate_postures("hammer", np.zeros(3), np.array([1.0, 0, 0, 0]), synergy=None),
                     ValueError)


@case("api-config-seed", "`ExperimentConfig(seed=-5).validate()`", r"seed: must be an integer >= 0, got -5")
def _(c):
    from graspaff.pipeline.config import ExperimentConfig

    return api_error(lambda: ExperimentConfig(objects=("hammer",), seed=-5).validate())


@case("api-model-object", "`AffordanceMixture.load(hammer_model, object_name='plate')`",
      r"hammer.json: object: the model was learned for 'hammer', not 'plate'")
def _(c):
    from graspaff.mixture import AffordanceMixture

    return api_error(lambda: AffordanceMixture.load(c.model, object_name="plate"))


@case("api-jsonl-not-object", "`read_jsonl` of a line `[1, 2]`", r"x.jsonl: line 1: must be a JSON object, got list")
def _(c):
    from graspaff.files import read_jsonl

    (c.case / "x.jsonl").write_text("[1, 2]\n{}\n")
    return api_error(lambda: read_jsonl(c.case / "x.jsonl"))


# --------------------------------------------------------------------------- runner


def run_case(ctx: Ctx, fn: Callable[[Ctx], str]) -> str:
    """Run one case in a fresh ``case`` folder; its message with machine-specific parts replaced."""
    shutil.rmtree(ctx.case, ignore_errors=True)
    ctx.case.mkdir()
    msg = fn(ctx)
    msg = (msg.replace(str(ctx.root), "<tmp>").replace(format_versions(library_versions()), "<installed versions>")
           .replace(repr(code_version()), "'<code version>'"))
    msg = re.sub(r"-[0-9a-f]{64}\.json", "-<key>.json", msg)
    # Where a cut JSON file stops parsing depends on how many digits its floats print with, and
    # a fitted model's last digits differ between BLAS kernels (CPU models): the position is not
    # part of the message's contract.
    return re.sub(r"line \d+ column \d+ \(char \d+\)", "<position>", msg)


def table(ctx: Ctx) -> str:
    """``docs/bad_inputs.md``: every case with the message it produces."""
    rows = []
    for name, what, _, fn in CASES:
        msg = run_case(ctx, fn).replace("|", "\\|")
        rows.append(f"| `{name}` | {what} | `{msg}` |")
    return "\n".join([
        "# Bad inputs and how they are refused",
        "",
        "Every file graspaff reads and every argument is validated before it is used; a bad one is "
        "refused with one line naming the file, the field and what is wrong (on the command line: "
        "`graspaff <command>: error: ...`, exit status 2, nothing written). The rows below are the "
        "output of `tests/pipeline/test_bad_inputs.py`, which checks each message (`<tmp>`: the test's "
        "folder; `<installed versions>`: mujoco, numpy and scipy as installed; `<code version>`: "
        "`git describe` of the checkout; `<key>`: a bounds cache key, which hashes the code; `<position>`: "
        "where a JSON parser stopped, which for a fitted model depends on the BLAS kernel). Regenerate with "
        "`.venv/bin/python tests/pipeline/test_bad_inputs.py > docs/bad_inputs.md`.",
        "",
        f"{len(rows)} bad inputs.",
        "",
        "| case | bad input | message |",
        "| --- | --- | --- |",
        *rows,
        "",
    ])


@pytest.fixture(scope="module")
def ctx(tmp_path_factory) -> Ctx:
    return build(tmp_path_factory.mktemp("bad"))


@pytest.fixture(scope="module")
def documented() -> dict[str, str]:
    """The message of every case in ``docs/bad_inputs.md``, by case name."""
    text = DOC.read_text()
    assert text.startswith("# Bad inputs"), "docs/bad_inputs.md has stray output: regenerate it"
    return {m.group(1): m.group(2) for m in re.finditer(r"^\| `([^`]+)` \| .* \| `(.*)` \|$", text, re.MULTILINE)}


@pytest.mark.parametrize("name, what, expect, fn", CASES, ids=[c[0] for c in CASES])
def test_bad_input_is_refused(ctx, documented, name, what, expect, fn):
    msg = run_case(ctx, fn)
    assert re.search(expect, msg), msg
    assert documented.get(name) == msg.replace("|", "\\|"), "docs/bad_inputs.md is stale: regenerate it"


def test_at_least_forty_cases_are_documented():
    assert len(CASES) >= 40 and len({c[0] for c in CASES}) == len(CASES)


if __name__ == "__main__":
    with tempfile.TemporaryDirectory() as tmp:
        sys.stdout.write(table(build(Path(tmp))))
