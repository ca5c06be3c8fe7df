"""The demonstration data set and its file format (NPZ, readable with plain numpy).

File format ``graspaff-demonstrations/1`` — a zip of ``.npy`` arrays, no pickles
(``numpy.load(path, allow_pickle=False)`` reads it), N samples, K grasp types:

============== ========== =========================================================
key            shape      meaning
============== ========== =========================================================
format         ()  str    ``"graspaff-demonstrations/1"``
object_name    ()  str    key of ``sim.objects.OBJECTS``
obj_p_hand     (N, 3) f8  hand origin in the object frame, m (as recorded: noisy)
obj_q_hand     (N, 4) f8  hand orientation, scalar-first unit quaternion, w >= 0
labels         (N,) i8    ground-truth grasp type, index into ``grasp_names``
grasp_names    (K,) str   grasp type names (``ObjectSpec.grasp_names`` order)
families       (K,) str   ``"watson"`` or ``"girdle"`` per type
synergies      (K,) str   hand synergy that closes each type (``"precision"``/``"power"``)
obj_ref_points (N, 3) f8  true grasp reference point of each sample, object frame, m
hand_s_true    (N, 3) f8  true hand-to-reference offset, hand frame, m
obj_p_hand_true (N, 3) f8 the noise-free postures the tracker recorded
obj_q_hand_true (N, 4) f8
time           (N,) f8    time stamp of each frame, s (one continuous session clock)
take           (N,) i8    index of the continuous take (sweep) each frame belongs to
fixed_offset   (3,) f8    the fixed-offset baseline's hand_s, from the calibration session
sim_success_rate (K,) f8  physical success rate per type when validated, else NaN
params         (1,) str   JSON: generator parameters, seed, code version (see docs)
============== ========== =========================================================

Ground truth holds exactly: ``obj_ref_points = obj_p_hand_true + R(obj_q_hand_true) hand_s_true``.
"""

from __future__ import annotations

import io
import json
import os
import zipfile
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from graspaff.results import atomic_write_bytes, to_jsonable
from graspaff.rotations import as_positions, as_unit_quaternions

__all__ = ["FORMAT", "Demonstrations"]

FORMAT = "graspaff-demonstrations/1"

_PER_SAMPLE = {
    "obj_p_hand": 3,
    "obj_q_hand": 4,
    "obj_ref_points": 3,
    "hand_s_true": 3,
    "obj_p_hand_true": 3,
    "obj_q_hand_true": 4,
}
_KEYS = (
    "format", "object_name", "obj_p_hand", "obj_q_hand", "labels", "grasp_names", "families",
    "synergies", "obj_ref_points", "hand_s_true", "obj_p_hand_true", "obj_q_hand_true", "time",
    "take", "fixed_offset", "sim_success_rate", "params",
)  # fmt: skip
# A fixed date for every zip member: same data -> byte-identical file.
_ZIP_DATE = (1980, 1, 1, 0, 0, 0)


@dataclass
class Demonstrations:
    """Demonstrations of one object with their ground truth (fields as in the file format)."""

    object_name: str
    obj_p_hand: np.ndarray
    obj_q_hand: np.ndarray
    labels: np.ndarray
    grasp_names: tuple[str, ...]
    families: tuple[str, ...]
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
        self.families = tuple(str(s) for s in self.families)
        self.synergies = tuple(str(s) for s in self.synergies)
        k = len(self.grasp_names)
        if len(self.families) != k or len(self.synergies) != k:
            raise ValueError(
                f"families, synergies: need one per grasp type ({k}), got {len(self.families)}, "
                f"{len(self.synergies)}"
            )
        bad = [f for f in self.families if f not in ("watson", "girdle")]
        if bad:
            raise ValueError(f"families: must be 'watson' or 'girdle', got {bad}")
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
        self.fixed_offset = np.asarray(self.fixed_offset, dtype=np.float64)
        if self.fixed_offset.shape != (3,) or not np.all(np.isfinite(self.fixed_offset)):
            raise ValueError(f"fixed_offset: need 3 finite numbers, got {self.fixed_offset!r}")
        self.sim_success_rate = np.asarray(self.sim_success_rate, dtype=np.float64)
        if self.sim_success_rate.shape != (k,):
            raise ValueError(f"sim_success_rate: need shape ({k},), got {self.sim_success_rate.shape}")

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
            families=self.families,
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
            "families": np.array(self.families, dtype=str),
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
        path = Path(path)
        if path.suffix != ".npz":
            path = path.with_name(path.name + ".npz")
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
        """Read a file written by :meth:`save` (validates the format tag and every field)."""
        path = Path(path)
        if not path.is_file():
            raise ValueError(f"path: no such file {str(path)!r}")
        with np.load(path, allow_pickle=False) as z:
            keys = set(z.files)
            need = set(_KEYS)
            missing = sorted(need - keys)
            if missing:
                raise ValueError(f"path: {path} is not a demonstrations file (missing {missing})")
            fmt = str(z["format"][()])
            if fmt != FORMAT:
                raise ValueError(f"path: {path} has format {fmt!r}, this reader knows {FORMAT!r}")
            a = {k: z[k] for k in need}
        return cls(
            object_name=str(a["object_name"][()]),
            obj_p_hand=a["obj_p_hand"],
            obj_q_hand=a["obj_q_hand"],
            labels=a["labels"],
            grasp_names=tuple(a["grasp_names"].tolist()),
            families=tuple(a["families"].tolist()),
            synergies=tuple(a["synergies"].tolist()),
            obj_ref_points=a["obj_ref_points"],
            hand_s_true=a["hand_s_true"],
            obj_p_hand_true=a["obj_p_hand_true"],
            obj_q_hand_true=a["obj_q_hand_true"],
            time=a["time"],
            take=a["take"],
            fixed_offset=a["fixed_offset"],
            sim_success_rate=a["sim_success_rate"],
            params=json.loads(str(a["params"][0])),
        )
