"""The experiment's results record: one per finished (object, run, algorithm), and their store.

A :class:`ResultsRecord` is built in one place, the run task
(:func:`graspaff.pipeline.tasks.run_task`), and validated in one place, when it is read
(:meth:`ResultsRecord.from_dict`: every field of a line is checked, and a bad one is refused
with :class:`~graspaff.exceptions.InputError` naming the field and the fault).

Sampled-back success is stored as counts: ``trials`` postures sampled from the chosen model
went through the grasp test and ``successes`` of them held; ``success`` is their fraction and
``success_ci`` its Wilson 95 % interval, so runs can be pooled exactly.

The physical judgement (:func:`graspaff.matching.judge_physically`) is made once, by the run
task, against the object's per-type ceilings (the runner computes the object's bounds before
its runs, :mod:`graspaff.pipeline.runner`), and every line carries it: ``physical_tpr``,
``physical_prc`` and each matched component's ``physical_status``.

Files written before these rules stay readable: :data:`OLD_FIELD_NAMES` maps the former names
of a line's fields (``sim_success``, ``sim_n``, ...) to the present ones, and
:meth:`ResultsRecord.judged` judges a line written before the run task judged
(:func:`graspaff.pipeline.layout.read_results` does so with the folder's bounds).

The store: every append rewrites the whole file with :func:`graspaff.files.atomic_write_text`,
so a reader (or a killed writer) only ever sees the old complete file or the new complete file,
never half a line. The file is small (one line per task, a few hundred at most), so rewriting it
costs nothing. It is read by :func:`graspaff.files.read_jsonl` (a torn last line is dropped with
a warning). Resume: :meth:`ResultsStore.finished` gives the keys already done; the experiment
runner skips them. One process (the runner's parent) writes; workers only return records.
"""

from __future__ import annotations

import copy
import dataclasses
import json
import math
import os
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any, Callable, Sequence

from graspaff.algorithms import ALGORITHMS
from graspaff.exceptions import InputError
from graspaff.files import atomic_write_text, read_jsonl, to_jsonable
from graspaff.matching import MatchResult, judge_physically
from graspaff.orientation import KINDS
from graspaff.statistics import wilson_interval

#: The former name of each renamed field of a results line (lines written before the success
#: count was stored under one name from the grasp test to the report).
OLD_FIELD_NAMES: dict[str, str] = {
    "sim_n": "trials",
    "sim_success": "success",
    "sim_success_ci": "success_ci",
    "sim_reasons": "failure_reasons",
    "sim_per_component": "per_component",
}

#: The former name of each renamed field of a success summary (a line's ``per_component``
#: entries, a bounds file's ceilings and floor).
OLD_SUMMARY_NAMES: dict[str, str] = {"n": "trials"}


def renamed_summary(summary: Any) -> Any:
    """``summary`` with its former field names (:data:`OLD_SUMMARY_NAMES`) replaced; any other
    value as it is (the validation that follows refuses it)."""
    if not isinstance(summary, dict):
        return summary
    out = {OLD_SUMMARY_NAMES.get(k, k): v for k, v in summary.items()}
    if isinstance(out.get("per_group"), list):
        out["per_group"] = [renamed_summary(g) for g in out["per_group"]]
    return out


def _renamed_line(line: dict) -> dict:
    """A results line with its former field names replaced (:data:`OLD_FIELD_NAMES`).

    A former line held no success count: it is the sum of its components' counts (every
    sampled-back posture is drawn from one component), exact where the fraction times the
    number of postures would need rounding.
    """
    if not any(old in line for old in OLD_FIELD_NAMES):
        return line
    out = {OLD_FIELD_NAMES.get(k, k): v for k, v in line.items()}
    if isinstance(out.get("per_component"), list):
        out["per_component"] = [renamed_summary(c) for c in out["per_component"]]
        counts = [c.get("successes") if isinstance(c, dict) else None for c in out["per_component"]]
        if "successes" not in out and all(_is_int(k) for k in counts):
            out["successes"] = sum(counts)
    return out


def _is_int(v: Any) -> bool:
    return isinstance(v, int) and not isinstance(v, bool)


def _is_number(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _count(v: Any) -> bool:
    return _is_int(v) and v >= 0


def _fraction_or_none(v: Any) -> bool:
    return v is None or (_is_number(v) and 0.0 <= v <= 1.0)


def _number_or_none(v: Any) -> bool:
    return v is None or _is_number(v)


def _interval_or_none(v: Any) -> bool:
    return v is None or (isinstance(v, list) and len(v) == 2 and all(_fraction_or_none(x) for x in v))


def _inside_folder(v: Any) -> bool:
    return isinstance(v, str) and bool(v) and not os.path.isabs(v) and ".." not in Path(v).parts


def _checked(ok: Callable[[Any], bool], what: str, **kw: Any) -> Any:
    """A dataclass field whose line value must pass ``ok`` (``what`` says what it must be)."""
    return field(metadata={"ok": ok, "what": what}, **kw)


@dataclass(frozen=True)
class ResultsRecord:
    """One results line: what one (object, run, algorithm) of the experiment gave.

    Every field is validated when a line is read (:meth:`from_dict`); the fields without a
    default are required, those with one may be missing from lines of older versions.

    Attributes
    ----------
    object, run, algorithm
        The key (:attr:`key`).
    tpr, prc, ari, test_cll, test_cll_per_sample, test_icl
        Cluster recovery on the test draw (``None``: not finite).
    n_watson, n_girdle, n_components, kinds, weights, n_parameters, offsets, fixed_offset
        The chosen model (saved at ``model_path``, relative to the results folder).
    trials, successes, success, success_ci
        Postures sampled back from the model into the grasp test, how many held, their
        fraction (``None`` without trials) and its Wilson 95 % interval.
    failure_reasons, per_component
        Counts of the failed postures' reasons; per component its ``trials``, ``successes``,
        ``success``, ``ci`` and ``contact_classes``.
    physical_tpr, physical_prc
        TPR and PRC after the physical judgement (``None``: not judged; no postures, or the
        rule needs a ceiling the object has none of).
    match
        The matching result, per component with its sampled-back counts and ``physical_status``.
    seed, stage_seeds, code_version, versions, params
        Where the numbers came from; ``params`` holds every configuration value.
    selection_table, offset_error, grasp_names, timing
        The model selection's table, the offset error per grasp type (m), the grasp types'
        names, the task's times (s).
    """

    object: str = _checked(lambda v: isinstance(v, str) and bool(v), "an object name")
    run: int = _checked(_count, "an integer >= 0")
    algorithm: str = _checked(lambda v: v in ALGORITHMS, " or ".join(repr(a) for a in ALGORITHMS))
    tpr: float | None = _checked(_fraction_or_none, "a fraction in [0, 1] or null")
    prc: float | None = _checked(_fraction_or_none, "a fraction in [0, 1] or null")
    test_cll: float | None = _checked(_number_or_none, "a number or null")
    n_watson: int = _checked(_count, "an integer >= 0")
    n_girdle: int = _checked(_count, "an integer >= 0")
    success: float | None = _checked(_fraction_or_none, "a fraction in [0, 1] or null")
    success_ci: list[float | None] | None = _checked(_interval_or_none, "null or [low, high] in [0, 1]")
    model_path: str = _checked(_inside_folder, "a path inside the results folder")
    seed: int = _checked(_count, "an integer >= 0")
    code_version: str = _checked(lambda v: isinstance(v, str), "a string")
    params: dict[str, Any] = _checked(lambda v: isinstance(v, dict) and isinstance(v.get("draw"), list),
                                      "a dictionary holding the draw sizes")
    trials: int = _checked(_count, "an integer >= 0")
    successes: int = _checked(_count, "an integer >= 0")
    match: MatchResult = _checked(lambda v: isinstance(v, dict), "a matching result")
    weights: list[float] = _checked(lambda v: isinstance(v, list) and all(_is_number(w) for w in v),
                                    "a list of weights")
    stage_seeds: dict[str, int] = _checked(lambda v: isinstance(v, dict) and _is_int(v.get("draw")),
                                           "a dictionary holding the draw's seed")
    timing: dict[str, float] = _checked(
        lambda v: isinstance(v, dict) and all(_is_number(v.get(k)) for k in ("select_s", "sim_s", "total_s")),
        "a dictionary holding select_s, sim_s and total_s in seconds")
    physical_tpr: float | None = _checked(_fraction_or_none, "a fraction in [0, 1] or null", default=None)
    physical_prc: float | None = _checked(_fraction_or_none, "a fraction in [0, 1] or null", default=None)
    failure_reasons: dict[str, int] = _checked(
        lambda v: isinstance(v, dict) and all(_count(c) for c in v.values()),
        "a dictionary of counts", default_factory=dict)
    per_component: list[dict[str, Any]] = _checked(
        lambda v: isinstance(v, list) and all(isinstance(c, dict) and _count(c.get("component"))
                                              and _count(c.get("trials")) and _count(c.get("successes"))
                                              for c in v),
        "a list of per-component summaries (component, trials, successes)", default_factory=list)
    ari: float | None = _checked(_number_or_none, "a number or null", default=None)
    n_components: int | None = _checked(lambda v: v is None or _count(v), "an integer >= 0", default=None)
    kinds: list[str] | None = _checked(lambda v: v is None or (isinstance(v, list) and all(k in KINDS for k in v)),
                                       f"a list of {' or '.join(map(repr, KINDS))}", default=None)
    n_parameters: int | None = _checked(lambda v: v is None or _count(v), "an integer >= 0", default=None)
    grasp_names: list[str] | None = _checked(
        lambda v: v is None or (isinstance(v, list) and all(isinstance(n, str) for n in v)),
        "a list of grasp type names", default=None)
    test_cll_per_sample: float | None = _checked(_number_or_none, "a number or null", default=None)
    test_icl: float | None = _checked(_number_or_none, "a number or null", default=None)
    selection_table: list[dict[str, Any]] | None = _checked(
        lambda v: v is None or (isinstance(v, list) and all(isinstance(row, dict) for row in v)),
        "a list of rows", default=None)
    fixed_offset: list[float] | None = _checked(
        lambda v: v is None or (isinstance(v, list) and len(v) == 3 and all(_is_number(x) for x in v)),
        "an offset (x, y, z) in metres", default=None)
    offsets: list[list[float]] | None = _checked(
        lambda v: v is None or (isinstance(v, list) and all(isinstance(o, list) and len(o) == 3 for o in v)),
        "a list of offsets (x, y, z) in metres", default=None)
    offset_error: list[float | None] | None = _checked(
        lambda v: v is None or (isinstance(v, list) and all(_number_or_none(x) for x in v)),
        "a list of offset errors in metres (null: no true positive)", default=None)
    versions: dict[str, str | None] | None = _checked(lambda v: v is None or isinstance(v, dict),
                                                      "a dictionary of library versions", default=None)

    @property
    def key(self) -> tuple[str, int, str]:
        """The identity of a results line: ``(object, run, algorithm)``."""
        return (self.object, self.run, self.algorithm)

    @property
    def needs_judgement(self) -> bool:
        """Whether its sampled-back postures were never judged: a line written before the
        run task judged (:meth:`judged` judges it)."""
        return self.trials > 0 and all(not c.physical_status for c in self.match.components)

    def judged(self, type_ceilings: Sequence[float | None] | None) -> ResultsRecord:
        """This record with the physical judgement made against its object's per-type ceilings.

        For lines written before the run task judged (it judges every new line itself).
        Without sampled-back postures there is nothing to judge: the record is returned as it
        is. ``type_ceilings`` ``None`` (no ceiling split by grasp type): the ``"purity"`` rule
        leaves it unjudged (:func:`graspaff.matching.judge_physically`).
        """
        if not self.trials:
            return self
        match = judge_physically(copy.deepcopy(self.match), type_ceilings)
        return dataclasses.replace(self, match=match, physical_tpr=match.physical_tpr,
                                   physical_prc=match.physical_prc)

    def to_dict(self) -> dict[str, Any]:
        """The results line: strict-JSON values (``nan`` as ``None``)."""
        line = {f.name: getattr(self, f.name) for f in fields(self)}
        line["match"] = self.match.to_dict()
        return to_jsonable(line)

    @classmethod
    def from_dict(cls, line: dict[str, Any]) -> ResultsRecord:
        """Validate one results line and build its record.

        Former field names are read through :data:`OLD_FIELD_NAMES`. Fields this version does
        not know are ignored.

        Raises
        ------
        InputError
            Naming the first missing or malformed field.
        """
        line = _renamed_line(line)
        specs = fields(cls)
        missing = [f.name for f in specs if f.name not in line
                   and f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING]
        if missing:
            raise InputError(f"missing required fields {missing}", field="record")
        for f in specs:
            if f.name in line and not f.metadata["ok"](line[f.name]):
                raise InputError(f"must be {f.metadata['what']}, got {line[f.name]!r}", field=f.name)
        kw = {f.name: line[f.name] for f in specs if f.name in line}
        if kw["successes"] > kw["trials"]:
            raise InputError(f"{kw['successes']} successes of {kw['trials']} trials", field="successes")
        fraction = kw["successes"] / kw["trials"] if kw["trials"] else None
        if (kw["success"] is None) != (fraction is None) or (
                fraction is not None and not math.isclose(kw["success"], fraction, rel_tol=1e-12, abs_tol=1e-15)):
            raise InputError(f"must be successes / trials ({fraction!r}), got {kw['success']!r}", field="success")
        # the interval is stored for readers of the file, but it follows from the counts: a line
        # whose interval is not theirs was edited or mixed up
        wilson = wilson_interval(kw["successes"], kw["trials"]) if kw["trials"] else None
        ci = kw["success_ci"]
        if (wilson is None) != (ci is None or all(v is None for v in ci)) or (
                wilson is not None and not all(math.isclose(a, b, rel_tol=1e-12, abs_tol=1e-15)
                                               for a, b in zip(ci, wilson))):
            raise InputError(f"must be the Wilson interval of successes / trials ({wilson!r}), got {ci!r}",
                             field="success_ci")
        m = kw["n_watson"] + kw["n_girdle"]
        try:
            kw["match"] = MatchResult.from_dict(line["match"])
        except (AttributeError, KeyError, TypeError, ValueError) as exc:
            raise InputError(f"is not a matching result ({type(exc).__name__}: {exc})", field="match") from None
        if sorted(c.component for c in kw["match"].components) != list(range(m)):
            raise InputError(f"must hold each of the {m} components once", field="match")
        if len(kw["weights"]) != m:
            raise InputError(f"must be {m} weights (n_watson + n_girdle)", field="weights")
        return cls(**kw)


class ResultsStore:
    """The JSON-lines results file of an experiment, with atomic appends and resume support.

    Parameters
    ----------
    path : path-like
        The ``.jsonl`` file (created on first append); every line is validated when it is read.

    Raises
    ------
    InputError
        When the file is corrupt or a line is malformed (naming the line and the field).
    """

    def __init__(self, path: str | os.PathLike):
        self.path = Path(path)
        self._records: list[ResultsRecord] = []
        # the file's lines as they will be written again, so an append serialises one record
        self._lines: list[str] = []

        def keep(line: dict) -> None:  # read_jsonl names the line of a refused record
            record = ResultsRecord.from_dict(line)
            self._records.append(record)
            self._lines.append(_line(record))

        read_jsonl(self.path, check=keep)

    def records(self) -> list[ResultsRecord]:
        """All finished records, in the order they finished."""
        return list(self._records)

    def finished(self) -> set[tuple[str, int, str]]:
        """Keys ``(object, run, algorithm)`` already in the store."""
        return {r.key for r in self._records}

    def append(self, record: ResultsRecord) -> None:
        """Add one finished record and rewrite the file atomically.

        The store keeps the record as a reader of the file will see it.

        Raises
        ------
        ValueError
            When the key is already stored.
        """
        if record.key in self.finished():
            raise ValueError(f"record: {record.key} is already in {self.path}")
        line = _line(record)
        kept = ResultsRecord.from_dict(json.loads(line))
        atomic_write_text(self.path, "".join(s + "\n" for s in [*self._lines, line]))
        self._records.append(kept)
        self._lines.append(line)


def _line(record: ResultsRecord) -> str:
    return json.dumps(record.to_dict(), allow_nan=False, sort_keys=True)
