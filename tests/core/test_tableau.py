"""The full model's Dormand-Prince pair is scipy's RK45, to the last bit; its step control uses scipy's constants."""

import numpy as np
import pytest
from scipy.integrate._ivp import rk

import granular
from granular import _full, full


@pytest.mark.parametrize("name", ["A", "B", "C", "E", "P"])
def test_tableau_equals_scipys_rk45_to_the_last_bit(name):
    # A stages, B 5th-order weights, C nodes, E error weights, P quartic dense output
    ours, scipys = getattr(_full, f"_{name}"), getattr(rk.RK45, name)
    assert ours.shape == scipys.shape
    np.testing.assert_array_equal(ours, scipys)


def test_step_size_control_is_scipys():
    assert (_full.SAFETY, _full.MIN_FACTOR, _full.MAX_FACTOR) == (rk.SAFETY, rk.MIN_FACTOR, rk.MAX_FACTOR)
    assert _full.ERROR_EXPONENT == -1 / (rk.RK45.error_estimator_order + 1)
    assert rk.RK45.n_stages + 1 == _full._A.shape[0] + 1 == _full._E.size  # FSAL: the 7th stage is f(y_new)


def test_emitted_status_codes_mean_what_granular_status_says():
    # each code is named after its STATUS entry ("full_model_" dropped); OK is the run without a failure
    for name in _full.STATUS_NAMES:
        meaning = "flowing" if name == "OK" else "full_model_" + name.lower()
        assert granular.STATUS[getattr(_full, name)] == meaning
    assert full.OK == _full.OK
