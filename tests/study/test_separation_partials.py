"""The separation check's counts, extremes and worst cases from the shards' summaries equal those of
:func:`granular.study.separation` over the whole ensemble, exactly; the per-bin maxima, on bins fixed from
the inputs' distributions, equal the maxima over the whole columns binned the same way."""

import numpy as np
import pytest
from conftest import default_config, merged

from granular import io
from granular import study as st
from granular.pipeline import run, steps
from granular.study import separation_partials as sp
from granular.study.estimators import t_quantile


@pytest.fixture(scope="module", params=[("erosion", 3, 1e-4), ("deposition", 4, 0.0009)])
def sharded(request, tmp_path_factory):
    scene, shards, threshold = request.param
    out = tmp_path_factory.mktemp(scene)
    box = {"e": {"distribution": "uniform", "lower": 0.55, "upper": 0.65}}  # some blocks drop
    cfg = merged(
        default_config(),
        {"fidelity": "closed_form", "N": 256, "shards": shards, "invalid_samples": "drop", "parameters": box},
    )
    cfg = merged(cfg, {"separation": {"threshold": threshold, "n_worst": 7}})
    study = st.resolve_config(cfg)
    files = steps.SceneFiles(*(str(out / f"{n}.nc") for n in run.SCENE_FILES))
    run.run_scene(study, scene, files, out, log=lambda line: None)
    parts, indicator = [], []
    for i in range(shards):
        design, ens = (io.read_netcdf(out / d / f"{i:03d}.nc") for d in ("design", "shards"))
        ens = one_speed(ens)
        parts.append(sp.scene_shard_separation(study, scene, design, ens))
        ratio = (ens[study.scene(scene).scene.wave_time] / ens["t_flow"]).values
        first = st.shard_blocks(study, i).start
        indicator.append(sp.indicator_sums(study, scene, ratio, ens["valid"].values, first))
    whole = [io.read_netcdf(p) for p in (files.samples, files.ensemble, files.separation)]
    whole = [whole[0], *(one_speed(ds) for ds in whole[1:])]
    return study, scene, sp.combine(parts, study.separation.n_worst), whole, indicator


def one_speed(ds):
    """A deposition scene's files at its (one) wave speed."""
    return ds.isel(wave_speed=0, drop=True) if "wave_speed" in ds.dims else ds


def test_counts_extremes_and_worst_cases_are_exact(sharded):
    study, scene, s, (_, _, sep), _ = sharded
    assert s.n_blocks_dropped == int(sep["n_blocks_dropped"])
    assert s.n_blocks_dropped > 0 or scene == "deposition"  # e up to 0.65 crosses k(e) = tan 29 deg only
    assert 0 < s.above_per_replicate.sum() < s.n_valid  # the claim fails in part of the box
    assert (s.n_valid, s.n_invalid) == (int(sep["n_valid"]), int(sep["n_invalid"]))
    assert s.worst_ratio[0] == float(sep["max_ratio"])
    assert np.array_equal(s.worst_ratio, sep["worst_ratio"].values)
    assert np.array_equal(s.worst_row, sep["worst_sample"].values)
    assert np.array_equal(s.worst_inputs, sep["worst_parameters"].values)
    assert bool(s.worst_ratio[0] < study.separation.threshold) == bool(sep["claim_holds"])
    np.testing.assert_array_equal(np.where(np.isfinite(s.exceed_min), s.exceed_min, np.nan), sep["exceed_min"].values)
    np.testing.assert_array_equal(np.where(np.isfinite(s.exceed_max), s.exceed_max, np.nan), sep["exceed_max"].values)


def test_the_fraction_above_and_its_interval_are_the_one_pass_ones(sharded):
    study, _, s, (_, _, sep), _ = sharded
    t = t_quantile(0.5 + study.sobol.confidence_level / 2, study.sobol.R - 1)
    frac, half = sp.fraction_above(s, t)
    assert frac == float(sep["fraction_above_threshold"])
    assert half == pytest.approx(float(sep["fraction_above_threshold_conf"]), rel=1e-12)


def test_per_bin_maxima_on_distribution_bins_are_those_of_the_whole_columns(sharded):
    study, scene, s, (samples, ens, sep), _ = sharded
    edges = sp.study_bin_edges(study, scene)
    valid = sep["valid"].values
    ratio = sep["ratio"].values
    for i, name in enumerate(study.inputs(scene)):
        x = samples[name].values
        lo, hi = study.input_distribution(scene, name).bounds
        assert (edges[i, 0], edges[i, -1]) == pytest.approx((lo, hi))
        which = sp.bin_of(edges[i], x[valid])
        expect = [ratio[valid][which == b].max() if (which == b).any() else -np.inf for b in range(edges.shape[1] - 1)]
        assert np.array_equal(s.bin_max[i], expect), name
    # the whole-column maximum is in some bin either way
    assert s.bin_max.max() == float(sep["max_ratio_in_bin"].max()) == float(sep["max_ratio"])


def test_the_failure_indicator_indices_from_partial_sums(sharded):
    """failure_S1, failure_ST and their intervals from the shards' sums: the one-pass ones to round-off,
    the noise flags exactly."""
    study, scene, _, (_, _, sep), indicator = sharded
    ds = sp.partial_failure_indices(study, scene, indicator)
    for name in ds.data_vars:
        a, b = sep[name].values, ds[name].values
        if a.dtype.kind == "f":
            np.testing.assert_allclose(b, a, rtol=1e-12, atol=1e-12 * np.abs(a).max())
        else:
            assert np.array_equal(a, b), name
