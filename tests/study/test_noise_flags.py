"""The above-noise flags read an index that round-off (or the model's stated accuracy) could produce
as zero: an input a function provably ignores is never flagged, however it enters the arithmetic.

The dummy cannot catch this: the model never sees it, so A_B^dummy = A bit for bit and its floor is
exactly 0, while an ignored input that does pass through the arithmetic leaves an ST of
O((eps |Y|)^2 / var) with a half-width of the same order.
"""

import numpy as np
import pytest

from granular import study

NAMES = ["x1", "x2", "x3", "x4", study.DUMMY]


def outputs(X):
    """Outputs of the unit design X (columns x1..x4, dummy); x4 enters each but cancels exactly in exact arithmetic."""
    x = -np.pi + 2.0 * np.pi * X[:, :4]
    one = np.cos(x[:, 3]) ** 2 + np.sin(x[:, 3]) ** 2  # 1 up to round-off
    ishigami = np.sin(x[:, 0]) + 7.0 * np.sin(x[:, 1]) ** 2 + 0.1 * x[:, 2] ** 4 * np.sin(x[:, 0])
    shift = 10.0 * X[:, 1] + 3.0 * X[:, 3]  # x2 and x4, added and taken away again
    return {
        "ishigami": ishigami * one,  # ignores x4 (and the dummy)
        "x1_only": (X[:, 0] + X[:, 0] ** 2 + shift) - shift,  # ignores x2, x3, x4
        # large mean: round-off is relative to |Y| ~ 1e6, not to the spread ~ 0.7
        "offset_x1": (1.0e6 + np.sin(x[:, 0])) * one * (np.exp(x[:, 1]) * np.exp(-x[:, 1])),  # ignores x2, x3, x4
    }


REAL = {"ishigami": {"S1": ["x1", "x2"], "ST": ["x1", "x2", "x3"]}, "x1_only": ["x1"], "offset_x1": ["x1"]}
IGNORED = {
    "ishigami": ["x4", "dummy"],
    "x1_only": ["x2", "x3", "x4", "dummy"],
    "offset_x1": ["x2", "x3", "x4", "dummy"],
}


@pytest.fixture(scope="module", params=["replicates", "bootstrap"])
def flagged(request):
    N, R = 2**12, 4
    reps = R if request.param == "replicates" else 1
    X = study.unit_design(NAMES, N, seed=7, replicates=reps)
    return study.indices_dataset(
        outputs(X), NAMES, N, interval=request.param, replicates=R, bootstrap=100, seed=7, second_order=False
    )


@pytest.mark.parametrize("out", list(IGNORED))
def test_round_off_is_not_a_sensitivity(flagged, out):
    """The ignored inputs' S1 and ST carry only round-off: not above the noise."""
    ds, ignored = flagged.sel(output=out), IGNORED[out]
    # x4 passes through the arithmetic: its ST is round-off, not exactly zero
    assert float(ds["ST"].sel(parameter="x4")) != 0.0
    for k in ("S1", "ST"):
        above = ds[f"{k}_above_noise"].sel(parameter=ignored).values
        assert not above.any(), (k, ignored, ds[k].sel(parameter=ignored).values)


def test_real_indices_stay_above_the_noise(flagged):
    ds = flagged
    for out, real in REAL.items():
        for k in ("S1", "ST"):
            params = real[k] if isinstance(real, dict) else real
            assert ds[f"{k}_above_noise"].sel(output=out, parameter=params).values.all(), (out, k, params)


def test_round_off_floor_is_stored_and_scales_with_the_mean(flagged):
    """The floor is written per output, and the 1e6 offset raises it by about (1e6 / sd)^2 for ST."""
    ds = flagged
    for k in ("S1", "ST"):
        floor = ds[f"roundoff_floor_{k}"]
        assert floor.attrs["units"] == "1" and "round-off" in floor.attrs["long_name"]
        assert (floor > 0).all()
    st = ds["roundoff_floor_ST"]
    assert float(st.sel(output="offset_x1")) > 1e10 * float(st.sel(output="x1_only"))
    assert "roundoff_floor" in ds.attrs["noise_floor_rule"] and ds.attrs["output_rtol"] == study.sobol.ROUNDOFF_RTOL


def test_a_constant_output_has_no_index_above_the_noise():
    N = 2**6
    ds = study.indices_dataset({"c": np.full(N * 7, 2.5)}, NAMES, N, bootstrap=20)
    for k in ("S1", "ST"):
        assert not ds[f"{k}_above_noise"].values.any()


def test_default_erosion_scene_t_flow_does_not_see_s():
    """The default erosion scene (adaptive fidelity, N = 1024): t_flow's ST(S) is ~7e-21. On the slow
    manifold t_flow ignores S; the full model, run on the 11 audited blocks, adds the bed transient,
    a relative change of ~2e-9 of t_flow, below the integrator's rtol (1e-8). One run at that rtol
    cannot tell such an effect from integrator error, so it is not flagged; c_hat (ST ~ 1) is."""
    cfg = study.default_study()
    samples = study.sample(cfg, "erosion")
    ensemble = study.gather([study.evaluate(cfg, "erosion", samples)], samples.sizes["sample"])
    sob = study.sobol_indices(cfg, "erosion", ensemble).sel(output="t_flow")
    assert 0.0 < float(sob["ST"].sel(parameter="S")) < 1e-15  # not exactly zero: the audited blocks
    assert float(sob["noise_floor_ST"]) == 0.0  # the dummy's floor alone cannot catch it
    assert not bool(sob["ST_above_noise"].sel(parameter="S"))
    assert not sob["S1_above_noise"].sel(parameter=["xi", "S", "Z", "dummy"]).values.any()
    assert not sob["ST_above_noise"].sel(parameter=["xi", "S", "Z", "dummy"]).values.any()
    assert bool(sob["ST_above_noise"].sel(parameter="c_hat")) and bool(sob["S1_above_noise"].sel(parameter="c_hat"))
    assert bool(sob["ST_above_noise"].sel(parameter="e"))
