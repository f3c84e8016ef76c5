"""separation.nc from the shards' summaries equals :func:`granular.study.separation` over the whole
ensemble: every variable exactly, but the failure indicator's indices (sums in another order: to 1e-12),
with the kept samples all of them or a seeded subsample; the mergeable parts equal their definitions over
every sample, and the audit's merge equals the audit of all rows at once."""

import numpy as np
import pytest
import xarray as xr
from conftest import default_config, merged

from granular import io
from granular import study as st
from granular.flag_codes import Fidelity
from granular.pipeline import run, steps
from granular.study import separation_partials as sp


def sharded_run(tmp_path, scene, shards, threshold, **changes):
    box = {"e": {"distribution": "uniform", "lower": 0.55, "upper": 0.65}}  # some blocks drop
    cfg = merged(
        default_config(),
        {"fidelity": "closed_form", "N": 256, "shards": shards, "invalid_samples": "drop", "parameters": box},
    )
    study = st.resolve_config(merged(cfg, {"separation": {"threshold": threshold, "n_worst": 7}, **changes}))
    files = steps.SceneFiles(*(str(tmp_path / f"{n}.nc") for n in run.SCENE_FILES))
    run.run_scene(study, scene, files, tmp_path, log=lambda line: None)
    samples, ensemble, from_partials = (io.read_netcdf(p) for p in (files.samples, files.ensemble, files.separation))
    return study, samples, ensemble, from_partials


def assert_same(got: xr.Dataset, want: xr.Dataset) -> None:
    assert sorted(got.variables) == sorted(want.variables)
    for name, var in want.variables.items():
        a, b = got[name].values, var.values
        if name.startswith("failure_") and b.dtype.kind == "f":
            np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-12 * np.nanmax(np.abs(b)), err_msg=name)
        else:
            np.testing.assert_array_equal(a, b, err_msg=name)
    assert got.attrs["verdict"] == want.attrs["verdict"]


@pytest.mark.parametrize(("scene", "shards", "threshold"), [("erosion", 3, 1e-4), ("deposition", 4, 0.0009)])
def test_separation_from_the_shards_is_that_of_the_whole_ensemble(tmp_path, scene, shards, threshold):
    study, samples, ensemble, got = sharded_run(tmp_path, scene, shards, threshold)
    want = st.separation(study, scene, samples, ensemble)
    assert 0 < float(want["fraction_above_threshold"].max()) < 1  # the claim fails in part of the box
    assert int(want["n_blocks_dropped"].max()) > 0 or scene == "deposition"  # e up to 0.65 crosses k(e)
    assert got.sizes["sample"] == samples.sizes["sample"]  # every sample kept
    assert_same(got, want)


def test_a_subsample_is_kept_alike_and_the_rest_is_exact(tmp_path, monkeypatch):
    """With fewer kept samples than rows: the rows of smallest key, whatever the sharding; counts, maxima,
    worst cases and bins over every sample, as their definitions give them."""
    monkeypatch.setattr(sp, "KEPT_SAMPLES", 700)
    study, samples, ensemble, got = sharded_run(tmp_path, "erosion", 3, 1e-4)
    want = st.separation(study, "erosion", samples, ensemble)
    assert_same(got, want)
    rows = samples["sample"].values
    smallest = np.sort(rows[np.argsort(sp.row_keys(study.seed, rows))[:700]])
    np.testing.assert_array_equal(got["sample"].values, smallest)
    ratio = (ensemble["t_e"] / ensemble["t_flow"]).values
    valid = ensemble["valid"].values.astype(bool) & np.isfinite(ratio)
    assert int(got["n_valid"]) == valid.sum() and int(got["n_invalid"]) == (~valid).sum()
    assert float(got["max_ratio"]) == ratio[valid].max()
    order = sorted(np.flatnonzero(valid), key=lambda i: (-ratio[i], i))[:7]
    np.testing.assert_array_equal(got["worst_sample"].values, rows[order])
    above = valid & (ratio > 1e-4)
    assert float(got["fraction_above_threshold"]) == above.sum() / valid.sum()
    for j, name in enumerate(study.inputs("erosion")):
        x = samples[name].values
        assert float(got["exceed_min"][j]) == x[above].min() and float(got["exceed_max"][j]) == x[above].max()
        edges = sp.study_bin_edges(study, "erosion")[j]
        which = sp.bin_of(edges, x)
        want_max = [ratio[valid & (which == b)].max() if (valid & (which == b)).any() else -np.inf for b in range(10)]
        np.testing.assert_array_equal(got["max_ratio_in_bin"].values[j], want_max)


def test_row_keys_are_distinct_and_uniform():
    keys = sp.row_keys(20160524, np.arange(1 << 16))
    assert np.unique(keys).size == keys.size
    u = keys / 2.0**64
    counts = np.bincount((u * 16).astype(int), minlength=16)
    assert abs(counts - 4096).max() < 5 * np.sqrt(4096)  # 16 equal bins, 5 sigma
    assert not np.array_equal(sp.row_keys(1, np.arange(8)), sp.row_keys(2, np.arange(8)))


def audit_ensemble(n: int, rng) -> tuple[xr.Dataset, xr.Dataset]:
    """A synthetic adaptive design and ensemble: the full model on a third of the rows, with exact ties."""
    full = rng.random(n) < 0.33
    reduced = rng.integers(1, 5, n).astype(float)  # ties in t_flow and its differences
    ens = xr.Dataset(
        {
            "t_e": ("sample", rng.integers(1, 4, n) * 1e-3),
            "t_flow": ("sample", np.where(full, reduced + rng.integers(-2, 3, n) * 0.25, reduced)),
            "t_flow_reduced": ("sample", reduced),
            "valid": ("sample", rng.random(n) > 0.05),
            "status": ("sample", np.zeros(n, dtype=np.int8), {"units": "1"}),
            "fidelity_used": ("sample", np.where(full, Fidelity.FULL, Fidelity.REDUCED).astype(np.int8)),
            "full_reason": ("sample", np.where(full, rng.integers(1, 4, n), 0).astype(np.int8)),
            "t_bed": ("sample", rng.integers(1, 6, n) * 1e-3),
            "bed_lags": ("sample", full & (rng.random(n) < 0.1)),
        }
    )
    return ens


def test_the_audit_merged_over_pieces_is_the_audit_of_all_rows():
    cfg = st.resolve_config(merged(default_config(), {"N": 64}))
    samples = st.sample(cfg, "erosion")
    n = samples.sizes["sample"]
    ens = audit_ensemble(n, np.random.default_rng(3))
    whole = sp.summarise(cfg, "erosion", samples, ens, indicator=False)
    step = cfg.block_size("erosion")
    cuts = [0, 5 * step, 6 * step, 40 * step, n]
    pieces = [sp.summarise(cfg, "erosion", samples.isel(sample=slice(a, b)), ens.isel(sample=slice(a, b)), False)
              for a, b in zip(cuts, cuts[1:], strict=False)]  # fmt: skip
    s = pieces[0]
    for p in pieces[1:]:
        s = sp.combine(s, p, cfg.separation.n_worst)
    a, w = s.audit, whole.audit
    for field in ("n_rows", "n_full", "n_bed_lags", "escalated"):
        assert getattr(a, field) == getattr(w, field), field
    for field in ("n_full_by_reason", "extreme_key", "extreme_sample", "extreme_parameters"):
        np.testing.assert_array_equal(getattr(a, field), getattr(w, field), err_msg=field)
    # the extremes by their definition: the first row of the largest |t_flow(full) - t_flow(reduced)|
    ran = ens["fidelity_used"].values == Fidelity.FULL
    diff = np.where(ran, np.abs(ens["t_flow"] - ens["t_flow_reduced"]).values, -1.0)
    assert a.extreme_sample[0] == np.flatnonzero(diff == diff.max())[0] and a.extreme_key[0] == diff.max()
    bed = np.where(ran, (ens["t_bed"] / ens["t_e"]).values, np.inf)
    assert a.extreme_sample[2] == np.flatnonzero(bed == bed.min())[0] and a.values()[2] == bed.min()
    xr.testing.assert_identical(s.kept, whole.kept)
