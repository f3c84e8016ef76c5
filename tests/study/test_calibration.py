"""The Sobol' intervals are honest: over 40 independent scramblings, the 95 % interval holds the true
index 90-99 % of the time and its mean half-width is 0.6-1.7 x 1.96 x the real RMS error, on Ishigami
and Sobol' G (analytic indices) and on the physics (against a high-N reference computed here), at two N.

The same check rejects SALib's bootstrap on the same designs (too wide by a factor growing with N),
so it can fail.
"""

import numpy as np
import pytest

from granular import study
from granular.accuracy import calibration as cal
from granular.accuracy.box import default_box

SEEDS = range(1, 41)
ISHIGAMI = ["x1", "x2", "x3", study.DUMMY]
G = [f"x{i}" for i in range(6)] + [study.DUMMY]
R = study.DEFAULTS["sobol"]["replicates"]


@pytest.fixture(scope="module")
def physics():
    box = default_box()
    names = [*box, study.DUMMY]
    model = cal.physics_model(box, "erosion")
    # an independent design (other seed, one scrambling) of 2^17 base rows: its error is far below
    # the errors tested at N <= 2^13
    return model, names, cal.reference_indices(model, names, 2**17, seed=99991)


def check(result):
    """Pooled over indices and seeds: coverage 90-99 %, mean width ratio 0.6-1.7; every index 0.5-2.2.

    With R = 4 a Student-t interval averages t_3 c_4(4) / 1.96 = 1.50 x the width of an interval of
    known sigma (its width is itself estimated from 3 dof); one index's ratio over 40 seeds scatters
    about +-15 % around that, hence the looser per-index band.
    """
    p = cal.pooled(result)
    assert 0.90 <= p["coverage"] <= 0.99, p
    assert 0.6 <= p["width_ratio_mean"] <= 1.7, p
    assert 0.5 <= p["width_ratio_min"] and p["width_ratio_max"] <= 2.2, p
    return p


@pytest.mark.statistical
@pytest.mark.parametrize("N", [2**10, 2**13])
def test_ishigami_intervals_are_calibrated(N):
    check(
        cal.interval_calibration(cal.ishigami, ISHIGAMI, N, {"y": cal.ishigami_indices(4)}, seeds=SEEDS, replicates=R)
    )


@pytest.mark.statistical
@pytest.mark.parametrize("N", [2**10, 2**13])
def test_sobol_g_intervals_are_calibrated(N):
    check(cal.interval_calibration(cal.sobol_g, G, N, {"y": cal.sobol_g_indices(7)}, seeds=SEEDS, replicates=R))


@pytest.mark.statistical
@pytest.mark.parametrize("N", [2**10, 2**13])
def test_physics_intervals_are_calibrated(physics, N):
    model, names, ref = physics
    check(cal.interval_calibration(model, names, N, ref, seeds=SEEDS, replicates=R))


def test_the_check_rejects_the_bootstrap():
    """On one scrambled design the bootstrap's width is many times the real error (issue 9)."""
    res = cal.interval_calibration(
        cal.ishigami, ISHIGAMI, 2**13, {"y": cal.ishigami_indices(4)}, seeds=SEEDS, interval="bootstrap", bootstrap=50
    )
    p = cal.pooled(res)
    assert p["coverage"] > 0.99 and p["width_ratio_mean"] > 5.0, p
    with pytest.raises(AssertionError):
        check(res)


def test_replicates_are_independent_scramblings_of_n_over_r_rows():
    N, D = 256, len(ISHIGAMI)
    U = study.unit_design(ISHIGAMI, N, seed=4, replicates=4)
    assert U.shape == (N * (D + 2), D)
    parts = U.reshape(4, N // 4 * (D + 2), D)
    seeds = study.replicate_seeds(4, 4)
    assert len(set(seeds)) == 4
    np.testing.assert_array_equal(parts[2], study.unit_design(ISHIGAMI, N // 4, seed=seeds[2]))
    with pytest.raises(ValueError, match="replicates = 3"):
        study.unit_design(ISHIGAMI, N, replicates=3)


def test_replicate_interval_is_student_t_on_the_replicate_spread():
    """With R replicates the index is the ratio of replicate means and the half-width t_{R-1} s / sqrt(R)."""
    from scipy import stats

    N, D, R_ = 2**10, len(ISHIGAMI), 8
    y = cal.ishigami(study.unit_design(ISHIGAMI, N, seed=9, replicates=R_))
    out = study.replicate_indices(y, D, False, R_, 0.95)
    per, var = out["ST_replicate"], out["variance_replicate"]
    num = per * var[:, None]
    est = num.mean(axis=0) / var.mean()
    np.testing.assert_allclose(out["ST"], est, rtol=1e-12)
    resid = (num - est * var[:, None]) / var.mean()
    half = stats.t.ppf(0.975, R_ - 1) * resid.std(axis=0, ddof=1) / np.sqrt(R_)
    np.testing.assert_allclose(out["ST_conf"], half, rtol=1e-10, atol=1e-15)
    assert out["ST"][-1] == 0.0 and out["ST_conf"][-1] == 0.0  # the dummy: exactly zero, zero width


def test_replicate_dataset_records_method_r_and_replicates():
    N, R_ = 2**12, 4
    y = cal.ishigami(study.unit_design(ISHIGAMI, N, second_order=True, seed=2, replicates=R_))
    ds = study.indices_dataset({"y": y}, ISHIGAMI, N, second_order=True, interval="replicates", replicates=R_)
    assert ds.attrs["interval"] == "replicates" and ds.attrs["replicates"] == R_
    assert ds["ST_replicate"].dims == ("output", "replicate", "parameter")
    assert ds["S2_replicate"].sizes["replicate"] == R_
    # the convergence record: prefixes take the first rows of every replicate; the last is the whole design
    np.testing.assert_allclose(ds["ST_convergence"].isel(n_base=-1).values, ds["ST"].values, rtol=1e-12)
    assert list(ds["n_base_used"].values) == [N // 4, N // 2, N]
    # the noise floor carries over: the dummy is never above it, x1 and x2 are
    above = dict(zip(ISHIGAMI, ds["ST_above_noise"].sel(output="y").values.astype(bool), strict=True))
    assert above["x1"] and above["x2"] and not above["dummy"]
    s2 = float(ds["S2"].sel(output="y", parameter="x1", parameter_2="x3"))
    assert s2 == pytest.approx(cal.ishigami_indices(4)["ST"][2], abs=0.05)  # S2(x1, x3) = V13 / V = ST(x3)


@pytest.mark.parametrize(
    ("sobol", "N", "match"),
    [
        ({"replicates": 3}, 1024, r"sobol.replicates = 3 must be a power of two"),
        ({"replicates": 256}, 1024, r"sobol.replicates = 256 .* N / replicates >= 8 .*replicates 2 \.\. 128"),
        ({"replicates": 1}, 1024, r"sobol.replicates = 1 must be an integer >= 2"),
        ({"interval": "jackknife"}, 1024, r"sobol.interval = 'jackknife' is not one of"),
    ],
)
def test_replicates_config_rules(tiny_config, sobol, N, match):
    with pytest.raises(study.ConfigError, match=match):
        study.resolve_config(tiny_config(N=N, sobol=sobol))


def test_bootstrap_interval_samples_one_scrambling(tiny_config):
    cfg = study.resolve_config(tiny_config(sobol={"interval": "bootstrap", "replicates": 3}))
    assert study.replicates(cfg) == 1
    samples = study.sample(cfg)
    assert samples.attrs["replicates"] == 1 and np.all(samples["replicate"].values == 0)
    U = study.unit_design(study.problem(cfg)["names"], cfg.N, seed=cfg.seed)
    np.testing.assert_array_equal(samples["dummy"].values, U[:, -1])  # the bootstrap's design is unchanged
