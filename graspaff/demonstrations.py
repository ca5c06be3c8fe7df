"""The demonstration data set and its file format (NPZ, readable with plain numpy).

File format ``graspaff-demonstrations/2`` — a zip of ``.npy`` arrays, no pickles
(``numpy.load(path, allow_pickle=False)`` reads it), N samples, K grasp types:

============== ========== =========================================================
key            shape      meaning
============== ========== =========================================================
format         ()  str    ``"graspaff-demonstrations/2"``
object_name    ()  str    the object's name (a key of the testbed's registry, ``sim.objects.OBJECTS``)
obj_p_hand     (N, 3) f8  hand origin in the object frame, m (as recorded: noisy)
obj_q_hand     (N, 4) f8  hand orientation, scalar-first unit quaternion, w >= 0
labels         (N,) i8    ground-truth grasp type, index into ``grasp_names``
grasp_names    (K,) str   grasp type names (``ObjectSpec.grasp_names`` order)
kinds          (K,) str   orientation kind per type, ``"watson"`` or ``"girdle"``
synergies      (K,) str   hand synergy that closes each type (``"precision"``/``"power"``)
obj_ref_points (N, 3) f8  true grasp reference point of each sample, object frame, m
hand_s_true    (N, 3) f8  true hand-to-reference offset, hand frame, m
obj_p_hand_true (N, 3) f8 the noise-free postures the tracker recorded
obj_q_hand_true (N, 4) f8
time           (N,) f8    time stamp of each frame, s (one continuous session clock)
take           (N,) i8    index of the continuous take (sweep) each frame belongs to
fixed_offset   (3,) f8    the fixed-offset algorithm's hand_s, from the calibration session
sim_success_rate (K,) f8  physical success rate per type when validated, else NaN
params         (1,) str   JSON: generator parameters, seed, code version (see docs)
============== ========== =========================================================

Format 1 is read too: the same members, with ``kinds`` stored as ``families``.

Ground truth holds exactly: ``obj_ref_points = obj_p_hand_true + R(obj_q_hand_true) hand_s_true``.
"""

from __future__ import annotations

import io
import json
import os
import re
import zipfile
import zlib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from graspaff.exceptions import InputError
from graspaff.files import MAX_FILE_EXTENT_M, atomic_write_bytes, to_jsonable
from graspaff.orientation import KINDS
from graspaff.rotations import as_positions, as_unit_quaternions

__all__ = ["FORMAT", "Demonstrations", "check_object_name"]

FORMAT = "graspaff-demonstrations/2"
#: The member that holds the grasp types' orientation kinds, per readable format.
_KIND_MEMBER = {FORMAT: "kinds", "graspaff-demonstrations/1": "families"}

# The file only names its object; whether the name is in the testbed's registry is for the
# layers that know the registry to check (the pipeline before it simulates, and ``sim``).
_OBJECT_NAME = re.compile(r"[a-z][a-z0-9_]*")

_PER_SAMPLE = {
    "obj_p_hand": 3,
    "obj_q_hand": 4,
    "obj_ref_points": 3,
    "hand_s_true": 3,
    "obj_p_hand_true": 3,
    "obj_q_hand_true": 4,
}
_KEYS = (
    "format", "object_name", "obj_p_hand", "obj_q_hand", "labels", "grasp_names", "kinds",
    "synergies", "obj_ref_points", "hand_s_true", "obj_p_hand_true", "obj_q_hand_true", "time",
    "take", "fixed_offset", "sim_success_rate", "params",
)  # fmt: skip
# The first bytes of a zip archive (an empty archive starts with the end-of-directory record).
_ZIP_MAGIC = (b"PK\x03\x04", b"PK\x05\x06")
# A fixed date for every zip member: same data -> byte-identical file.
_ZIP_DATE = (1980, 1, 1, 0, 0, 0)


def check_object_name(name: object) -> str:
    """``name`` if it is a valid object name (lower-case letters, digits, ``_``; a letter first).

    Raises
    ------
    InputError
        Naming the field ``object_name`` and the value.
    """
    if not isinstance(name, str) or not _OBJECT_NAME.fullmatch(name):
        raise InputError(f"must be a lower-case name of letters, digits and '_' (such as 'hammer'), got {name!r}",
                         field="object_name")
    return name


def npz_path(path: str | os.PathLike) -> Path:
    """The file :meth:`Demonstrations.save` writes for ``path`` (``.npz`` appended if missing)."""
    path = Path(path)
    return path if path.suffix == ".npz" else path.with_name(path.name + ".npz")


@dataclass
class Demonstrations:
    """Demonstrations of one object with their ground truth (fields as in the file format)."""

    object_name: str
    obj_p_hand: np.ndarray
    obj_q_hand: np.ndarray
    labels: np.ndarray
    grasp_names: tuple[str, ...]
    kinds: tuple[str, ...]
    synergies: tuple[str, ...]
    obj_ref_points: np.ndarray
    hand_s_true: np.ndarray
    obj_p_hand_true: np.ndarray
    obj_q_hand_true: np.ndarray
    time: np.ndarray
    take: np.ndarray
    fixed_offset: np.ndarray
    sim_success_rate: np.ndarray
    params: dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        check_object_name(self.object_name)
        self.obj_p_hand = as_positions(self.obj_p_hand, "obj_p_hand")
        n = self.obj_p_hand.shape[0]
        self.obj_q_hand = as_unit_quaternions(self.obj_q_hand, "obj_q_hand")
        self.obj_p_hand_true = as_positions(self.obj_p_hand_true, "obj_p_hand_true")
        self.obj_q_hand_true = as_unit_quaternions(self.obj_q_hand_true, "obj_q_hand_true")
        self.obj_ref_points = as_positions(self.obj_ref_points, "obj_ref_points")
        self.hand_s_true = as_positions(self.hand_s_true, "hand_s_true")
        for key in _PER_SAMPLE:
            if getattr(self, key).shape[0] != n:
                raise ValueError(f"{key}: has {getattr(self, key).shape[0]} rows, obj_p_hand has {n}")
        self.grasp_names = tuple(str(s) for s in self.grasp_names)
        self.kinds = tuple(str(s) for s in self.kinds)
        self.synergies = tuple(str(s) for s in self.synergies)
        k = len(self.grasp_names)
        if len(self.kinds) != k or len(self.synergies) != k:
            raise ValueError(
                f"kinds, synergies: need one per grasp type ({k}), got {len(self.kinds)}, "
                f"{len(self.synergies)}"
            )
        bad = [kind for kind in self.kinds if kind not in KINDS]
        if bad:
            raise ValueError(f"kinds: must be {' or '.join(repr(kind) for kind in KINDS)}, got {bad}")
        if not isinstance(self.params, dict):
            raise ValueError(f"params: must be a dictionary, got {type(self.params).__name__}")
        self.labels = np.asarray(self.labels)
        if self.labels.shape != (n,) or not np.issubdtype(self.labels.dtype, np.integer):
            raise ValueError(f"labels: need integer shape ({n},), got {self.labels.dtype} {self.labels.shape}")
        self.labels = self.labels.astype(np.int64)
        if n and (self.labels.min() < 0 or self.labels.max() >= k):
            raise ValueError(f"labels: must index grasp_names (0..{k - 1})")
        self.time = np.asarray(self.time, dtype=np.float64)
        self.take = np.asarray(self.take).astype(np.int64)
        if self.time.shape != (n,) or self.take.shape != (n,):
            raise ValueError(f"time, take: need shape ({n},), got {self.time.shape}, {self.take.shape}")
        if not np.all(np.isfinite(self.time)):
            raise ValueError("time: holds NaN or inf")
        self.fixed_offset = np.asarray(self.fixed_offset, dtype=np.float64)
        if self.fixed_offset.shape != (3,) or not np.all(np.isfinite(self.fixed_offset)):
            raise ValueError(f"fixed_offset: need 3 finite numbers, got {self.fixed_offset!r}")
        self.sim_success_rate = np.asarray(self.sim_success_rate, dtype=np.float64)
        if self.sim_success_rate.shape != (k,):
            raise ValueError(f"sim_success_rate: need shape ({k},), got {self.sim_success_rate.shape}")
        rate = self.sim_success_rate[~np.isnan(self.sim_success_rate)]
        if np.any((rate < 0) | (rate > 1)):
            raise ValueError(f"sim_success_rate: must be fractions in [0, 1] or NaN, got {self.sim_success_rate.tolist()}")

    def __len__(self) -> int:
        return int(self.obj_p_hand.shape[0])

    @property
    def seed(self) -> int | None:
        return self.params.get("seed")

    def counts(self) -> dict[str, int]:
        """Number of samples of each grasp type."""
        c = np.bincount(self.labels, minlength=len(self.grasp_names))
        return {name: int(c[i]) for i, name in enumerate(self.grasp_names)}

    def subset(self, index) -> "Demonstrations":
        """Samples selected by a boolean mask or an index array (per-type fields are kept)."""
        idx = np.asarray(index)
        if idx.dtype == bool and idx.shape != (len(self),):
            raise ValueError(f"index: boolean mask needs shape ({len(self)},), got {idx.shape}")
        kw = {key: getattr(self, key)[idx] for key in (*_PER_SAMPLE, "labels", "time", "take")}
        return Demonstrations(
            object_name=self.object_name,
            grasp_names=self.grasp_names,
            kinds=self.kinds,
            synergies=self.synergies,
            fixed_offset=self.fixed_offset,
            sim_success_rate=self.sim_success_rate,
            params=dict(self.params),
            **kw,
        )

    # ------------------------------------------------------------------ file format

    def _arrays(self) -> dict[str, np.ndarray]:
        return {
            "format": np.array(FORMAT),
            "object_name": np.array(self.object_name),
            "obj_p_hand": self.obj_p_hand,
            "obj_q_hand": self.obj_q_hand,
            "labels": self.labels,
            "grasp_names": np.array(self.grasp_names, dtype=str),
            "kinds": np.array(self.kinds, dtype=str),
            "synergies": np.array(self.synergies, dtype=str),
            "obj_ref_points": self.obj_ref_points,
            "hand_s_true": self.hand_s_true,
            "obj_p_hand_true": self.obj_p_hand_true,
            "obj_q_hand_true": self.obj_q_hand_true,
            "time": self.time,
            "take": self.take,
            "fixed_offset": self.fixed_offset,
            "sim_success_rate": self.sim_success_rate,
            "params": np.array([json.dumps(to_jsonable(self.params), sort_keys=True, allow_nan=False)]),
        }

    def save(self, path: str | os.PathLike) -> Path:
        """Write the data set to ``path`` (``.npz`` appended if missing), atomically.

        The zip members carry a fixed date, so equal data sets give byte-identical files.
        """
        path = npz_path(path)
        archive = io.BytesIO()
        with zipfile.ZipFile(archive, mode="w") as zf:
            for key, arr in self._arrays().items():
                buf = io.BytesIO()
                np.lib.format.write_array(buf, arr, allow_pickle=False)
                info = zipfile.ZipInfo(f"{key}.npy", date_time=_ZIP_DATE)
                info.compress_type = zipfile.ZIP_DEFLATED
                info.external_attr = 0o644 << 16
                zf.writestr(info, buf.getvalue())
        atomic_write_bytes(path, archive.getvalue())
        return path

    @classmethod
    def load(cls, path: str | os.PathLike) -> "Demonstrations":
        """Read a file written by :meth:`save`, validating the archive, the format tag and every field.

        Raises
        ------
        InputError
            One line naming ``path``, the field and what is wrong: a missing, empty, truncated
            or corrupt file, something that is not an NPZ archive, a missing or unknown format,
            a missing member, a member of the wrong type, shape or values, invalid ``params``.
        """
        path = Path(path)
        if not path.is_file():
            raise InputError("no such file" if not path.exists() else "is not a file", path=path)
        with open(path, "rb") as fh:
            magic = fh.read(4)
        if not magic:
            raise InputError("is empty", path=path)
        if magic not in _ZIP_MAGIC:
            raise InputError(f"is not an NPZ (zip) archive (it starts with {magic!r})", path=path)
        try:
            z = np.load(path, allow_pickle=False)
        except (OSError, ValueError, EOFError, zipfile.BadZipFile) as exc:
            raise InputError(f"is not a readable NPZ archive ({type(exc).__name__}: {exc})", path=path) from None
        with z:
            member = {key: key for key in _KEYS}
            if "kinds" not in z.files and "families" in z.files:
                member["kinds"] = "families"
            missing = sorted(set(member.values()) - set(z.files))
            if missing:
                raise InputError(f"is not a demonstrations file (missing {missing})", path=path)
            a = {}
            for key in _KEYS:
                try:
                    a[key] = z[member[key]]
                except (OSError, ValueError, EOFError, zipfile.BadZipFile, zlib.error) as exc:
                    raise InputError(f"cannot be read ({type(exc).__name__}: {exc})", path=path,
                                     field=key) from None
        for key in ("format", "object_name"):
            if a[key].shape != () or a[key].dtype.kind != "U":
                raise InputError(f"must be one string, got {a[key].dtype} {a[key].shape}", path=path, field=key)
        fmt = str(a["format"][()])
        if fmt not in _KIND_MEMBER:
            raise InputError(f"{fmt!r} is not a format this reader knows ({', '.join(map(repr, _KIND_MEMBER))})",
                             path=path, field="format")
        if member["kinds"] != _KIND_MEMBER[fmt]:
            raise InputError(f"a {fmt!r} file stores the kinds as {_KIND_MEMBER[fmt]!r}, this one as "
                             f"{member['kinds']!r}", path=path, field="format")
        for key in ("grasp_names", "kinds", "synergies", "params"):
            if a[key].ndim != 1 or a[key].dtype.kind != "U":
                raise InputError(f"must be a 1-d string array, got {a[key].dtype} {a[key].shape}",
                                 path=path, field=key)
        for key in set(_KEYS) - {"format", "object_name", "grasp_names", "kinds", "synergies", "params"}:
            if a[key].dtype.kind not in "iuf":
                raise InputError(f"must be numeric, got {a[key].dtype}", path=path, field=key)
        if a["params"].shape != (1,):
            raise InputError(f"must hold one JSON string, got shape {a['params'].shape}", path=path, field="params")
        try:
            params = json.loads(str(a["params"][0]))
        except ValueError as exc:
            raise InputError(f"is not valid JSON ({exc})", path=path, field="params") from None
        if not isinstance(params, dict):
            raise InputError(f"must be a JSON object, got {type(params).__name__}", path=path, field="params")
        for key in ("obj_p_hand", "obj_ref_points", "hand_s_true", "obj_p_hand_true", "fixed_offset"):
            far = np.abs(a[key]).max(initial=0.0)
            if far > MAX_FILE_EXTENT_M:  # NaN passes here and is named by the constructor
                raise InputError(f"holds a coordinate of {far:.3g} m, beyond {MAX_FILE_EXTENT_M:g} m",
                                 path=path, field=key)
        try:
            return cls(
                object_name=str(a["object_name"][()]),
                obj_p_hand=a["obj_p_hand"],
                obj_q_hand=a["obj_q_hand"],
                labels=a["labels"],
                grasp_names=tuple(a["grasp_names"].tolist()),
                kinds=tuple(a["kinds"].tolist()),
                synergies=tuple(a["synergies"].tolist()),
                obj_ref_points=a["obj_ref_points"],
                hand_s_true=a["hand_s_true"],
                obj_p_hand_true=a["obj_p_hand_true"],
                obj_q_hand_true=a["obj_q_hand_true"],
                time=a["time"],
                take=a["take"],
                fixed_offset=a["fixed_offset"],
                sim_success_rate=a["sim_success_rate"],
                params=params,
            )
        except InputError as exc:
            raise InputError(exc.reason, path=path, field=exc.field) from None
        except ValueError as exc:  # the constructor's checks name the field
            raise InputError(str(exc), path=path) from None
