"""The records a study is made of: a Distribution's inverse CDF and bounds, the Saltelli block size."""

import numpy as np
import pytest
from scipy import stats

from granular import study
from granular.study.blocks import rows_per_block
from granular.study.records import Distribution

U = np.linspace(0.0, 1.0, 101)


@pytest.mark.parametrize(
    "entry, expected",
    [
        ({"distribution": "uniform", "lower": 2, "upper": 6}, 2 + 4 * U),
        ({"distribution": "loguniform", "lower": 1e-2, "upper": 1e2}, 10.0 ** (-2 + 4 * U)),
        (
            {"distribution": "truncnormal", "lower": 0.5, "upper": 0.7, "mean": 0.6, "sd": 0.05},
            np.clip(stats.truncnorm(-2, 2, loc=0.6, scale=0.05).ppf(U), 0.5, 0.7),
        ),
        (
            {"distribution": "lognormal", "lower": 1e7, "upper": 1e9, "median": 1e8, "sigma": 1.0},
            np.clip(np.exp(stats.truncnorm(-np.log(10), np.log(10), loc=np.log(1e8), scale=1.0).ppf(U)), 1e7, 1e9),
        ),
    ],
)
def test_a_distribution_maps_the_unit_interval_by_its_inverse_cdf(entry, expected):
    dist = Distribution.from_entry(entry)
    np.testing.assert_allclose(dist.ppf(U), expected, rtol=1e-12)
    assert (
        dist.bounds == (entry["lower"], entry["upper"]) == pytest.approx((dist.ppf(U)[0], dist.ppf(U)[-1]), rel=1e-14)
    )
    assert dist.entry() == entry and not dist.constant
    np.testing.assert_array_equal(study.transform(entry, U), dist.ppf(U))  # one inverse CDF, bit for bit


def test_a_constant_has_its_value_for_bounds_and_is_not_sampled():
    dist = Distribution.from_entry({"value": 0.3, "distribution": "constant"})
    assert dist.constant and dist.bounds == (0.3, 0.3)
    assert list(dist.entry()) == ["distribution", "value"]  # canonical order
    with pytest.raises(study.ConfigError, match="cannot be sampled"):
        study.transform(dist, U)


def test_the_study_holds_its_inputs_as_distributions():
    s = study.default_study()
    assert all(isinstance(d, Distribution) for d in s.distributions.values())
    assert s.uncertain_parameters == tuple(n for n, d in s.distributions.items() if not d.constant)
    assert s.scene("ease").angles == ("phi1",) and s.input_distribution("ease", "phi1").bounds == (22.0, 27.5)
    assert s.input_spec("ease", "phi1") == dict(s.scene("ease").entry["phi1"])


@pytest.mark.parametrize("second_order", [False, True])
def test_one_block_size_for_the_design_and_the_study(second_order):
    s = study.default_study().replace(N=32, second_order=second_order)
    D = len(s.design_names("ease"))
    assert rows_per_block(D, second_order) == (2 * D + 2 if second_order else D + 2) == s.block_size("ease")
    names = list(s.design_names("ease"))
    assert study.unit_design(names, 32, second_order=second_order).shape == (32 * s.block_size("ease"), D)
