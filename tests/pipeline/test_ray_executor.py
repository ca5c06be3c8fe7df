"""The Ray executor on a local Ray instance gives the numbers of the local executor."""

import pytest

ray = pytest.importorskip("ray", reason="optional extra: pip install '.[ray]'")

from graspaff.algorithms import ALGORITHMS  # noqa: E402
from graspaff.pipeline.config import ExperimentConfig  # noqa: E402
from graspaff.pipeline.runner import run_experiment  # noqa: E402

CONFIG = ExperimentConfig(objects=("plate",), runs=2, attempts=2, steps=3, samples_back=4,
                          max_components=2, seed=11, draw=(24, 8, 8, 12), n_per_type=30)


def _strip(records):
    return {r.key: {k: v for k, v in r.to_dict().items() if k != "timing"} for r in records}


@pytest.fixture(scope="module")
def local_ray():
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    yield
    ray.shutdown()


def test_ray_matches_serial(local_ray, tmp_path):
    via_ray = run_experiment(CONFIG, tmp_path / "ray", executor="ray", progress=False)
    assert ray.is_initialized()  # the executor reused the test's instance and left it running
    serial = run_experiment(CONFIG, tmp_path / "serial", executor="serial", progress=False)
    assert len(via_ray) == 2 * len(ALGORITHMS)  # one object, two runs
    a, b = _strip(via_ray), _strip(serial)
    assert a.keys() == b.keys()
    diff = {k: sorted(f for f in a[k] if a[k][f] != b[k].get(f)) for k in a if a[k] != b[k]}
    assert not diff, f"fields differing between Ray and serial: {diff}"
    for r in via_ray:
        assert (tmp_path / "ray" / r.model_path).read_bytes() == (tmp_path / "serial" / r.model_path).read_bytes()
