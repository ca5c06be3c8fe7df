"""Model file format 3 (object, versions), the readers of formats 1 and 2, versions without MuJoCo."""

import json
import subprocess
import sys

import numpy as np
import pytest

from graspaff.exceptions import InputError
from graspaff.files import check_output_dir, check_output_file
from graspaff.mixture import AffordanceMixture
from graspaff.provenance import check_versions, library_versions
from graspaff.synthetic import two_rings


@pytest.fixture(scope="module")
def model():
    data = two_rings(n_per_ring=40, random_state=0)
    return AffordanceMixture(0, 2, n_init=2, max_iter=4, random_state=0).fit(data.obj_p_hand, data.obj_q_hand), data


def test_format_3_round_trip_records_object_and_versions(model, tmp_path):
    m, data = model
    m.save(tmp_path / "m.json", object_name="plate")
    d = json.loads((tmp_path / "m.json").read_text())
    assert d["version"] == 3 and d["object"] == "plate" and d["versions"] == library_versions()
    back = AffordanceMixture.load(tmp_path / "m.json", object_name="plate")
    np.testing.assert_array_equal(back.score_samples(data.obj_p_hand, data.obj_q_hand),
                                  m.score_samples(data.obj_p_hand, data.obj_q_hand))


@pytest.mark.parametrize("version", [1, 2])
def test_older_formats_are_still_read_where_no_object_is_asked_for(model, tmp_path, version):
    m, data = model
    d = m.to_dict("plate")
    d["version"] = version
    del d["object"], d["versions"]
    if version == 1:
        for key in ("converged", "center", "scale"):
            del d["fitted"][key]
    (tmp_path / "old.json").write_text(json.dumps(d))
    back = AffordanceMixture.load(tmp_path / "old.json")
    np.testing.assert_array_equal(back.predict(data.obj_p_hand, data.obj_q_hand),
                                  m.predict(data.obj_p_hand, data.obj_q_hand))
    assert hasattr(back, "center_") == (version == 2)
    with pytest.raises(InputError, match=f"format version {version} records no object"):
        AffordanceMixture.load(tmp_path / "old.json", object_name="plate")


def test_input_error_carries_file_and_field():
    exc = InputError("must be\n  positive", path="a/b.json", field="weights")
    assert (exc.path, exc.field, exc.reason) == ("a/b.json", "weights", "must be positive")
    assert str(exc) == "a/b.json: weights: must be positive" and isinstance(exc, ValueError)


def test_output_checks_accept_what_can_be_written(tmp_path):
    assert check_output_file(tmp_path / "new" / "deeper" / "f.json", "out") == tmp_path / "new" / "deeper" / "f.json"
    assert check_output_dir(tmp_path / "fresh", "out") == tmp_path / "fresh"
    assert not (tmp_path / "new").exists() and not (tmp_path / "fresh").exists()  # nothing created
    assert list(tmp_path.iterdir()) == []  # and no probe left behind


def test_versions_check_names_both_sets():
    other = dict(library_versions(), numpy="0.0")
    with pytest.raises(InputError, match=r"x.json: versions: made with .*numpy 0.0.* this run has .*numpy " + np.__version__):
        check_versions(other, "x.json")
    check_versions(library_versions(), "x.json")


def test_library_versions_do_not_import_mujoco():
    code = ("import sys, graspaff.provenance as r; v = r.library_versions(); "
            "assert 'mujoco' not in sys.modules, 'mujoco imported'; print(sorted(v))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "['mujoco', 'numpy', 'scipy']"
