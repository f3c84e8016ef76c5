"""The study chain on the physics: design, sharded evaluation, indices, separation; reproducibility."""

import dataclasses
from pathlib import Path

import numpy as np
import pytest
import xarray as xr
import yaml

from granular import io, study
from granular.study import evaluation

ROOT = Path(__file__).resolve().parents[2]


def config(**changes):
    with open(ROOT / "config" / "config.yaml") as f:
        cfg = yaml.safe_load(f)
    cfg.update(N=64, shards=3)
    cfg["sobol"]["bootstrap"] = 30
    cfg["sobol"]["replicates"] = 2  # N = 16 in some tests: N / R >= 8 base rows per replicate
    for key, value in changes.items():
        if isinstance(value, dict) and isinstance(cfg.get(key), dict):
            cfg[key].update(value)
        else:
            cfg[key] = value
    return study.resolve_config(cfg)


def chain(cfg, scene):
    samples = study.sample(cfg)
    shards = [study.evaluate(cfg, scene, samples.isel(sample=study.shard_slice(cfg, i))) for i in range(cfg.shards)]
    ensemble = study.gather(shards, samples.sizes["sample"])
    return (
        samples,
        ensemble,
        study.sobol_indices(cfg, scene, ensemble),
        study.separation(cfg, scene, samples, ensemble),
    )


@pytest.fixture(scope="module")
def erosion():
    cfg = config(fidelity="reduced")
    return cfg, *chain(cfg, "erosion")


def test_design_is_seeded_and_distributed(erosion):
    cfg, samples, *_ = erosion
    again = study.sample(cfg)
    for name in samples.data_vars:
        np.testing.assert_array_equal(samples[name].values, again[name].values)
    other = study.sample(cfg.replace(seed=cfg.seed + 1))
    assert not np.array_equal(samples["S"].values, other["S"].values)
    assert samples.sizes["sample"] == cfg.N * (len(study.problem(cfg)["names"]) + 2)
    spec = cfg.parameters["S"]
    logS = np.log10(samples["S"].values)
    assert np.log10(spec["lower"]) <= logS.min() and logS.max() <= np.log10(spec["upper"])
    # log-uniform: the decades are about equally populated
    counts = np.histogram(logS, bins=4, range=(7, 11))[0]
    assert counts.min() > 0.7 * counts.mean()


def test_shards_are_whole_blocks_and_cover_the_design(erosion):
    cfg, samples, *_ = erosion
    step = study.block_size(cfg)
    rows = [study.shard_slice(cfg, i) for i in range(cfg.shards)]
    assert rows[0].start == 0 and rows[-1].stop == samples.sizes["sample"]
    assert all(a.stop == b.start for a, b in zip(rows, rows[1:], strict=False))
    assert all(r.start % step == 0 and r.stop % step == 0 for r in rows)


def test_sharded_evaluation_equals_one_piece(erosion):
    cfg, samples, ensemble, *_ = erosion
    whole = study.evaluate(cfg, "erosion", samples)
    for name in ("t_e", "t_flow", "tau_lin", "status"):
        np.testing.assert_array_equal(whole[name].values, ensemble[name].values)


def test_reduced_model_indices_that_vanish_exactly(erosion):
    """t_e (Eq. 28) does not depend on c_hat or e; on the slow manifold t_flow ignores xi, S and Z."""
    _, _, _, sob, _ = erosion
    for out, params in (("t_e", ["c_hat", "e", "dummy"]), ("t_flow", ["xi", "S", "Z", "dummy"])):
        st = sob["ST"].sel(output=out, parameter=params).values
        assert np.all(st == 0.0), (out, st)
        assert not sob["ST_above_noise"].sel(output=out, parameter=params).values.any()
    assert bool(sob["ST_above_noise"].sel(output="t_e", parameter="S"))
    assert bool(sob["ST_above_noise"].sel(output="t_flow", parameter="c_hat"))


def test_separation_invariants(erosion):
    cfg, samples, ensemble, _, sep = erosion
    ratio = (ensemble["t_e"] / ensemble["t_flow"]).values
    np.testing.assert_array_equal(sep["ratio"].values, ratio)
    assert float(sep["max_ratio"]) == ratio.max()
    assert float(sep["fraction_above_threshold"]) == np.mean(ratio > cfg.separation.threshold)
    worst = sep["worst_ratio"].values
    assert worst[0] == ratio.max() and np.all(np.diff(worst) <= 0)
    i = int(sep["worst_sample"][0])
    for j, name in enumerate(sep["parameter"].values):
        assert sep["worst_parameters"].values[0, j] == samples[name].values[i]
    assert float(sep["max_ratio_in_bin"].max()) == ratio.max()
    nb = sep.sizes["bin"]
    for j, name in enumerate(sep["parameter"].values):  # each bin's maximum over the samples inside it
        x = samples[name].values
        for b in range(nb):
            lo, hi = sep["bin_lower"].values[j, b], sep["bin_upper"].values[j, b]
            inside = (x >= lo) & ((x < hi) if b < nb - 1 else (x <= hi))
            assert sep["max_ratio_in_bin"].values[j, b] == (ratio[inside].max() if inside.any() else -np.inf)
    assert bool(sep["claim_holds"]) == (ratio.max() < cfg.separation.threshold)
    assert "HOLDS" in study.verdict(sep)


def test_claim_fails_below_the_observed_ratio():
    cfg = config(separation={"threshold": 1e-6})
    *_, sep = chain(cfg, "erosion")
    assert not study.claim_holds(sep) and "FAILS" in study.verdict(sep)
    assert 0 < float(sep["fraction_above_threshold"]) <= 1


def test_wave_speeds_kept_apart_in_deposition():
    cfg = config(wave_speed=["isothermal", "isentropic"], shards=1)
    _, ens, sob, sep = chain(cfg, "deposition")
    assert list(ens["wave_speed"].values) == ["isothermal", "isentropic"]
    assert ens["t_d"].dims == ("wave_speed", "sample")
    assert not np.array_equal(ens["t_d"].sel(wave_speed="isothermal"), ens["t_d"].sel(wave_speed="isentropic"))
    assert sob["S1"].dims == ("wave_speed", "output", "parameter")
    assert sep["max_ratio"].dims == ("wave_speed",)
    assert "isentropic" in study.verdict(sep)
    _, ens_e, *_ = chain(cfg, "erosion")
    assert "wave_speed" not in ens_e.dims  # the option does not apply to erosion


def test_dropping_blocks_outside_the_dense_limit():
    cfg = config(invalid_samples="drop", parameters={"e": {"distribution": "uniform", "lower": 0.55, "upper": 0.68}})
    samples, ens, sob, sep = chain(cfg, "erosion")
    invalid = ~ens["valid"].values.reshape(cfg.N, -1)
    assert invalid.any()
    assert int(sob["n_blocks_dropped"]) == invalid.any(axis=1).sum() == sob.attrs["n_blocks_dropped"]
    assert np.all(np.isfinite(sob["ST"].values))  # never a NaN index
    assert np.all(sob["ST"].sel(parameter="dummy").values == 0.0)
    assert int(sep["n_invalid"]) == invalid.sum()
    assert set(np.unique(ens["status"].values[~ens["valid"].values])) == {2}  # tan phi1 >= k(e)


def test_invalid_samples_refused_at_analysis_if_they_appear():
    cfg = config(invalid_samples="drop", parameters={"e": {"distribution": "uniform", "lower": 0.55, "upper": 0.68}})
    samples = study.sample(cfg)
    ens = study.evaluate(cfg, "erosion", samples)
    with pytest.raises(RuntimeError, match="Sobol' blocks hold invalid samples.*final_slope_at_or_above"):
        # invalid samples the config check did not foresee (the check is bypassed here)
        study.sobol_indices(dataclasses.replace(cfg, invalid_samples="refuse"), "erosion", ens)


def test_same_config_same_numbers(erosion, tmp_path):
    cfg, samples, ensemble, sob, sep = erosion
    _, ens2, sob2, sep2 = chain(cfg, "erosion")
    for a, b in ((ensemble, ens2), (sob, sob2), (sep, sep2)):
        xr.testing.assert_identical(a, b)
    # and through the files
    io.write_netcdf(sob, tmp_path / "a.nc", provenance=study.provenance(cfg, "erosion"))
    back = io.read_netcdf(tmp_path / "a.nc")
    np.testing.assert_array_equal(back["ST"].values, sob["ST"].values)
    assert back.attrs["seed"] == cfg.seed and back.attrs["N"] == cfg.N
    for key in ("sampler", "estimator", "confidence_level", "bootstrap_resamples", "fidelity", "created"):
        assert key in back.attrs
    assert "wave_speed" not in back.attrs  # an erosion scene: the option does not apply
    assert study.provenance(cfg, "deposition")["wave_speed"] == "isothermal"
    assert io.config_from_attrs(back) == cfg.config()


def test_adaptive_fidelity_runs_full_model_on_audit_and_flagged_blocks():
    cfg = config(fidelity="adaptive", N=16, shards=1, adaptive={"audit_fraction": 0.05, "threshold": 1e-4})
    samples = study.sample(cfg)
    ens = study.evaluate(cfg, "erosion", samples)
    step = study.block_size(cfg)
    full = ens["fidelity_used"].values == 3
    ratio = (ens["t_e"] / ens["t_flow_reduced"]).values
    audit = samples["audit"].values
    # the audit is ceil(5 % of 16) = 1 whole block; a block with one ratio above the threshold runs whole
    assert audit.reshape(16, step).all(axis=1).sum() == 1 and audit.sum() == step
    expected = (audit | (ratio > 1e-4)).reshape(16, step).any(axis=1).repeat(step)
    np.testing.assert_array_equal(full, expected)
    assert full.any() and not full.all()
    reason = ens["full_reason"].values
    np.testing.assert_array_equal(reason > 0, full)
    assert np.all((reason[audit] & 2) > 0) and not np.any(reason & 4)
    assert np.all(np.isfinite(ens["t_bed"].values[full])) and np.all(np.isnan(ens["t_bed"].values[~full]))
    assert np.all(ens["n_switch"].values[full] == 1) and np.all(ens["n_switch"].values[~full] == -1)
    # the full model's t_flow is close to the reduced one (the paper's claim) but not identical
    rel = np.abs(ens["t_flow"].values[full] / ens["t_flow_reduced"].values[full] - 1)
    assert 0 < rel.max() < 1e-6
    np.testing.assert_array_equal(ens["t_flow"].values[~full], ens["t_flow_reduced"].values[~full])
    # only the erosion side of the switching system ran
    assert ens.attrs["n_eval_erosion"] > 0 and ens.attrs["n_eval_deposition"] == 0
    assert ens.attrs["effects"] == "erosion_wave, sidewall_friction, slow_manifold, bed_dynamics"


def test_adaptive_shards_take_the_audit_decision_on_the_whole_design(monkeypatch):
    """With the escalation forced (every full run reported as lagging), every shard runs the full model
    everywhere, because each decides on the whole design's audit, not on the audit blocks it holds."""
    cfg = config(fidelity="adaptive", N=16, shards=4, adaptive={"audit_fraction": 0.05})
    samples = study.sample(cfg)
    monkeypatch.setattr(evaluation, "bed_lags", lambda scene, full, thr: np.ones(full.sizes["sample"], dtype=bool))
    shards = [
        study.evaluate(cfg, "erosion", samples.isel(sample=study.shard_slice(cfg, i)), audit_samples=samples)
        for i in range(4)
    ]
    ens = study.gather(shards, samples.sizes["sample"])
    assert np.all(ens["fidelity_used"].values == 3) and np.all(ens["full_reason"].values & 4)
    assert ens.attrs["escalated"] == 1
    # without the whole design, the three shards holding no audit block would not escalate
    alone = [study.evaluate(cfg, "erosion", samples.isel(sample=study.shard_slice(cfg, i))) for i in range(4)]
    assert sorted(int(a.attrs["escalated"]) for a in alone) == [0, 0, 0, 1]


def test_bed_lags_reads_the_full_models_evidence():
    from granular import Scene

    ok = xr.Dataset(
        {
            "valid": ("sample", [True, True, True, True, False]),
            "t_bed": ("sample", [1e-3, 1e-3, np.nan, 2.0, 1e-3]),
            "t_flow": ("sample", [50.0, 50.0, 50.0, 50.0, 50.0]),
            "n_switch": ("sample", [1, 2, 1, 1, 1]),
        }
    )
    np.testing.assert_array_equal(study.bed_lags(Scene.step(28, 29), ok, 0.01), [False, True, True, True, True])
    # an arrest scene switches twice when its bed keeps up: onto mu_b = alpha, then the arrest
    np.testing.assert_array_equal(study.bed_lags(Scene.arrest(28, 21), ok, 0.01), [False, False, True, True, True])


def test_audit_summary_equals_an_independent_full_run():
    """separation.nc's audit: the largest |t_flow(full) - t_flow(reduced)| over the audited samples, recomputed
    here by calling the model core at both fidelities on exactly those samples."""
    from granular import timescales

    cfg = config(fidelity="adaptive", N=32, shards=1, adaptive={"audit_fraction": 0.1})
    samples, ens, _, sep = chain(cfg, "erosion")
    idx = np.flatnonzero(samples["audit"].values)
    params = study.model_parameters(cfg, samples.isel(sample=idx))
    scene = cfg.scene("erosion").scene
    full = timescales(scene, params, fidelity="full", rtol=cfg.rtol)
    red = timescales(scene, params, fidelity="reduced")
    diff = np.abs(full["t_flow"].values - red["t_flow"].values)
    ext = sep["audit_extreme_value"]
    assert float(ext.sel(extreme="max_abs_difference_t_flow")) == diff.max()
    assert float(ext.sel(extreme="max_rel_difference_t_flow")) == (diff / red["t_flow"].values).max()
    assert int(sep["audit_extreme_sample"].sel(extreme="max_abs_difference_t_flow")) == idx[np.argmax(diff)]
    bed = full["t_bed"].values / full["t_e"].values
    assert float(ext.sel(extreme="max_t_bed_over_t_wave")) == bed.max()
    # the bed reaches mu_b = alpha long before the wave alone would carry it to the final depth
    assert 0 < bed.min() and bed.max() < 0.1
    assert int(sep["n_full"]) == idx.size and int(sep["n_full_by_reason"].sel(reason="audit")) == idx.size
    assert "max |t_flow full - reduced|" in study.verdict(sep)


def test_full_fidelity_sees_what_the_slow_manifold_cannot():
    """On the slow manifold t_flow ignores xi, S and Z exactly; the full model's erosion bed transient brings
    them in, tiny but not zero, and the correction t_flow(full) - t_flow(reduced) follows the bed's stiffness S
    (the erosion wave, Eq. 19). Deposition never evaluates the bed's erosion closure: exactly zero there too."""
    cfg = config(fidelity="full", N=64, shards=1, rtol=1e-10)
    _, ens, sob, _ = chain(cfg, "erosion")
    st = sob["ST"].sel(output="t_flow")
    assert np.all(st.sel(parameter=["xi", "S", "Z"]).values > 0)
    assert np.all(st.sel(parameter=["xi", "S", "Z"]).values < 1e-12)
    corr = sob["ST"].sel(output="t_flow_minus_t_flow_reduced")
    assert corr.idxmax("parameter") == "S" and float(corr.sel(parameter="S")) > 0.5
    assert "t_bed" in sob["output"].values
    _, ens_d, sob_d, _ = chain(cfg, "deposition")
    assert np.all(sob_d["ST"].sel(output="t_flow", parameter=["xi", "S", "Z"]).values == 0.0)
    assert ens_d.attrs["n_eval_erosion"] == 0 and ens_d.attrs["n_eval_deposition"] > 0
