"""graspaff.files: a torn middle line is corruption, atomic JSON writes; the code version."""

import json
import math
import os

import numpy as np
import pytest

from graspaff.files import atomic_write_json, read_jsonl
from graspaff.provenance import code_version


def test_corrupt_middle_line_raises(tmp_path):
    path = tmp_path / "results.jsonl"
    path.write_text('{"a": 1}\n{broken\n{"b": 2}\n')
    with pytest.raises(ValueError, match="line 2"):
        read_jsonl(path)


def test_atomic_json_and_version(tmp_path):
    p = tmp_path / "sub" / "x.json"
    atomic_write_json(p, {"v": np.arange(3), "nan": math.nan})
    assert json.loads(p.read_text()) == {"v": [0, 1, 2], "nan": None}
    v = code_version()
    assert isinstance(v, str) and v
    assert not any(n.endswith(".tmp") for n in os.listdir(p.parent))
