"""The Sobol' chain (design -> indices -> noise floor -> convergence -> dropped blocks) on the Ishigami
function, whose indices are known in closed form, before it is trusted on the physics."""

import numpy as np
import pytest

from granular import study

A, B = 7.0, 0.1
NAMES = ["x1", "x2", "x3", study.DUMMY]


def ishigami(X):
    x = -np.pi + 2.0 * np.pi * X[:, :3]  # the dummy column X[:, 3] is ignored
    return np.sin(x[:, 0]) + A * np.sin(x[:, 1]) ** 2 + B * x[:, 2] ** 4 * np.sin(x[:, 0])


def analytic():
    """Ishigami & Homma (1990); Saltelli et al. (2008), Sec. 4.6."""
    V1 = 0.5 * (1 + B * np.pi**4 / 5) ** 2
    V2 = A**2 / 8
    V13 = 8 * B**2 * np.pi**8 / 225
    V = V1 + V2 + V13
    return {
        "S1": np.array([V1, V2, 0.0, 0.0]) / V,
        "ST": np.array([V1 + V13, V2, V13, 0.0]) / V,
        "S2_13": V13 / V,
    }


@pytest.fixture(scope="module")
def second_order_indices():
    N = 2**12
    X = study.unit_design(NAMES, N, second_order=True, seed=11)
    return study.indices_dataset({"y": ishigami(X)}, NAMES, N, second_order=True, bootstrap=100, seed=11)


def test_design_shape_and_power_of_two():
    assert study.unit_design(NAMES, 64).shape == (64 * (len(NAMES) + 2), len(NAMES))
    assert study.unit_design(NAMES, 64, second_order=True).shape == (64 * (2 * len(NAMES) + 2), len(NAMES))
    with pytest.raises(ValueError, match="N = 100 is not a power of two"):
        study.unit_design(NAMES, 100)


def test_ishigami_first_and_total_order(second_order_indices):
    ds, ref = second_order_indices.sel(output="y"), analytic()
    np.testing.assert_allclose(ds["S1"].values, ref["S1"], atol=0.03)
    np.testing.assert_allclose(ds["ST"].values, ref["ST"], atol=0.03)
    # the analytic values lie inside the bootstrap intervals, save for chance at 95 %: allow one miss
    inside = np.abs(ds["ST"].values - ref["ST"]) <= ds["ST_conf"].values + 1e-12
    assert inside.sum() >= 3


def test_ishigami_second_order(second_order_indices):
    ds, ref = second_order_indices.sel(output="y"), analytic()
    s2 = ds["S2"]
    assert s2.sel(parameter="x1", parameter_2="x3") == pytest.approx(ref["S2_13"], abs=0.05)
    assert abs(float(s2.sel(parameter="x1", parameter_2="x2"))) < 0.05
    assert abs(float(s2.sel(parameter="x2", parameter_2="x3"))) < 0.05
    assert np.isnan(s2.sel(parameter="x3", parameter_2="x1"))  # lower triangle is not estimated


def test_dummy_noise_floor_flags(second_order_indices):
    ds = second_order_indices.sel(output="y")
    # the model ignores the dummy: f(A_B^dummy) = f(A) row by row, so its S1 and ST vanish exactly
    assert float(ds["S1"].sel(parameter="dummy")) == 0.0
    assert float(ds["ST"].sel(parameter="dummy")) == 0.0
    above_s1 = dict(zip(NAMES, ds["S1_above_noise"].values.astype(bool), strict=True))
    above_st = dict(zip(NAMES, ds["ST_above_noise"].values.astype(bool), strict=True))
    assert above_s1 == {"x1": True, "x2": True, "x3": False, "dummy": False}  # S1(x3) = 0 analytically
    assert above_st == {"x1": True, "x2": True, "x3": True, "dummy": False}
    # S2 pairs with the dummy are estimator noise: the S2 floor is positive, x1-x3 rises above it
    assert float(ds["noise_floor_S2"]) > 0.0
    assert bool(ds["S2_above_noise"].sel(parameter="x1", parameter_2="x3"))
    assert not bool(ds["S2_above_noise"].sel(parameter="x2", parameter_2="x3"))


def test_convergence_record_nested_prefixes():
    N = 2**11
    X = study.unit_design(NAMES, N, seed=5)
    ds = study.indices_dataset({"y": ishigami(X)}, NAMES, N, bootstrap=50, seed=5)
    assert list(ds["n_base"].values) == [N // 4, N // 2, N]
    # the last prefix is the full design: same numbers as the main estimate
    np.testing.assert_array_equal(ds["ST_convergence"].isel(n_base=-1).values, ds["ST"].values)
    # the first prefix is the design of N/4 rows: identical to analysing that design on its own
    small = study.indices_dataset({"y": ishigami(X[: N // 4 * 6])}, NAMES, N // 4, bootstrap=50, seed=5)
    np.testing.assert_array_equal(ds["ST_convergence"].isel(n_base=0).values, small["ST"].values)
    # the error against the analytic ST shrinks from N/4 to N (checked on the sum over parameters)
    err = np.abs(ds["ST_convergence"].values[:, 0, :] - analytic()["ST"]).sum(axis=1)
    assert err[-1] < err[0]


def test_dropped_blocks_keep_the_estimator_consistent():
    N = 2**12
    X = study.unit_design(NAMES, N, seed=3)
    keep = np.random.default_rng(0).random(N) > 0.2
    ds = study.indices_dataset({"y": ishigami(X)}, NAMES, N, bootstrap=50, seed=3, keep=keep)
    assert ds.attrs["n_blocks_dropped"] == int((~keep).sum())
    ref = analytic()
    np.testing.assert_allclose(ds["S1"].sel(output="y").values, ref["S1"], atol=0.04)
    np.testing.assert_allclose(ds["ST"].sel(output="y").values, ref["ST"], atol=0.04)
    assert float(ds["ST"].sel(output="y", parameter="dummy")) == 0.0  # blocks stayed aligned


def test_bootstrap_reproducible_even_with_seed_zero():
    """SALib's analyze skips seeding when seed is falsy; ours must not."""
    N = 2**8
    X = study.unit_design(NAMES, N, seed=0)
    y = ishigami(X)
    a = study.salib_indices(y, NAMES, False, 100, 0.95, seed=0)
    b = study.salib_indices(y, NAMES, False, 100, 0.95, seed=0)
    np.testing.assert_array_equal(a["S1_conf"], b["S1_conf"])
    np.testing.assert_array_equal(a["ST_conf"], b["ST_conf"])
    c = study.salib_indices(y, NAMES, False, 100, 0.95, seed=1)
    assert not np.array_equal(a["ST_conf"], c["ST_conf"])


def test_constant_output_gives_zero_indices_not_nan():
    N = 2**6
    ds = study.indices_dataset({"c": np.full(N * 6, 2.5)}, NAMES, N, bootstrap=20)
    assert bool(ds["constant_output"].sel(output="c"))
    assert np.all(ds["S1"].values == 0.0) and np.all(ds["ST"].values == 0.0)


def test_non_finite_kept_output_is_an_error():
    N = 2**6
    y = np.ones(N * 6)
    y[7] = np.nan
    with pytest.raises(ValueError, match="not finite"):
        study.indices_dataset({"y": y}, NAMES, N, bootstrap=20)


@pytest.mark.parametrize("second_order", [False, True])
def test_fast_engine_equals_salib(second_order):
    """The vectorised bootstrap computes SALib's estimators on SALib's resamples: same numbers."""
    N = 2**9
    X = study.unit_design(NAMES, N, second_order=second_order, seed=2)
    y = ishigami(X)
    ref = study.salib_indices(y, NAMES, second_order, 60, 0.9, 7, engine="salib")
    fast = study.salib_indices(y, NAMES, second_order, 60, 0.9, 7, engine="fast")
    for key in ("S1", "S1_conf", "ST", "ST_conf") + (("S2", "S2_conf") if second_order else ()):
        np.testing.assert_allclose(fast[key], ref[key], rtol=0, atol=1e-12, equal_nan=True, err_msg=key)


def test_bootstrap_streamed_over_row_chunks_equals_salib():
    """The bootstrap holds a chunk of rows x resamples at a time, never N x resamples: same numbers."""
    from granular.study.estimators import _fast_indices

    N = 2**9
    X = study.unit_design(NAMES, N, second_order=True, seed=2)
    y = ishigami(X)
    ref = study.salib_indices(y, NAMES, True, 60, 0.9, 7, engine="salib")
    fast = _fast_indices(y, len(NAMES), True, 60, 0.9, study.bootstrap_seed(7), chunk_elements=60 * 37)
    for key in ("S1", "S1_conf", "ST", "ST_conf", "S2", "S2_conf"):
        np.testing.assert_allclose(fast[key], ref[key], rtol=0, atol=1e-12, equal_nan=True, err_msg=key)


def test_estimator_core_is_salibs_estimators():
    """The numerators every path calls, over Var Y, are SALib's first_order, total_order and second_order."""
    from SALib.analyze import sobol as salib

    from granular.study.estimators import (
        closed_second_order_numerator,
        first_order_numerator,
        interaction_effect,
        total_order_numerator,
    )

    N, D = 2**9, len(NAMES)
    y = ishigami(study.unit_design(NAMES, N, second_order=True, seed=2))
    Yb = ((y - y.mean()) / y.std()).reshape(N, 2 * D + 2)
    A, B, AB, BA = Yb[:, 0], Yb[:, -1], Yb[:, 1 : D + 1], Yb[:, D + 1 : 2 * D + 1]
    var = np.var(np.r_[A, B])
    S1 = first_order_numerator(A[:, None], AB, B[:, None]) / var  # all parameters at once, as the replicate path
    ST = total_order_numerator(A[:, None], AB) / var
    for j in range(D):
        assert S1[j] == pytest.approx(salib.first_order(A, AB[:, j], B), abs=1e-14)
        assert ST[j] == pytest.approx(salib.total_order(A, AB[:, j], B), abs=1e-14)
        for k in range(j + 1, D):
            S2 = interaction_effect(closed_second_order_numerator(A, AB[:, k], BA[:, j], B) / var, S1[j], S1[k])
            assert S2 == pytest.approx(salib.second_order(A, AB[:, j], AB[:, k], BA[:, j], B), abs=1e-14)


def test_per_wave_speed_concatenates_and_joins_attributes():
    """One analysis per wave speed, concatenated on wave_speed; named attributes joined, the rest the first part's."""
    import xarray as xr

    from granular.study.outputs import per_wave_speed

    speeds = ["isothermal", "isentropic"]
    ens = xr.Dataset({"t": (("wave_speed", "sample"), np.arange(6.0).reshape(2, 3))}, coords={"wave_speed": speeds})

    def one(e, w):
        return xr.Dataset({"total": ((), float(e["t"].sum()))}, attrs={"verdict": f"{w} ok", "N": 3})

    ds = per_wave_speed(ens, one, joined={"verdict": " | ".join, "absent": list})
    assert ds["total"].values.tolist() == [3.0, 12.0] and ds["wave_speed"].values.tolist() == speeds
    assert ds.attrs == {"verdict": "isothermal ok | isentropic ok", "N": 3, "wave_speed": "isothermal, isentropic"}
    flat = per_wave_speed(ens.isel(wave_speed=0, drop=True), one, joined={"verdict": " | ".join})
    assert flat.attrs == {"verdict": "None ok", "N": 3} and "wave_speed" not in flat.dims


@pytest.mark.parametrize("df", [1, 2, 3, 4, 9, 39])
@pytest.mark.parametrize("p", [0.5, 0.95, 0.975, 0.995])
def test_t_quantile_is_scipy_stats_t_ppf(p, df):
    from scipy import stats

    assert study.estimators.t_quantile(p, df) == stats.t.ppf(p, df)
