"""The optimised EM and model selection reproduce the numbers of the implementation before it
was optimised for speed (``fixtures/em_golden.npz``, see ``make_em_golden.py``).

Where the floating-point order of a computation changed, values agree to ~1e-10 relative;
the selected model and the ICL ranking of the combinations are identical.
"""

from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np
import pytest

FIXTURES = Path(__file__).with_name("fixtures")
RTOL = 1e-10


def _generator():
    spec = importlib.util.spec_from_file_location("make_em_golden", FIXTURES / "make_em_golden.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@pytest.fixture(scope="module")
def golden_and_now():
    golden = dict(np.load(FIXTURES / "em_golden.npz"))
    return golden, _generator().outputs(golden)


def test_every_output_matches_the_pre_optimisation_numbers(golden_and_now):
    golden, now = golden_and_now
    for key, value in now.items():
        # Absolute floor: quantities that are zero up to rounding (off-diagonal covariances of
        # aligned clusters) carry no relative precision.
        scale = np.max(np.abs(golden[key])) if golden[key].size else 0.0
        np.testing.assert_allclose(value, golden[key], rtol=RTOL, atol=1e-13 * scale, err_msg=key)


@pytest.mark.parametrize("offset", ["learned", "fixed"])
def test_selection_picks_the_same_model_with_the_same_ranking(golden_and_now, offset):
    golden, now = golden_and_now
    np.testing.assert_array_equal(now[f"select_{offset}_chosen"], golden[f"select_{offset}_chosen"])
    for col in (3, 4):  # ICL on validation A and B
        np.testing.assert_array_equal(
            np.argsort(now[f"select_{offset}_table"][:, col]),
            np.argsort(golden[f"select_{offset}_table"][:, col]),
        )
