"""sobol.nc from the shards' partial sums equals sobol.nc from the whole ensemble in one pass.

Each case runs a real small sharded study through the rules (:func:`granular.pipeline.run.run_scene`, which
writes partials/NNN.nc and lets analyse combine them), then computes the indices again the old way,
:func:`granular.study.sobol_indices` over the gathered ensemble.nc, and compares every variable:
integers, flags and labels exactly, floats to 1e-12 of the variable's largest magnitude (a value that is
zero by structure, an S2 of two inputs an output ignores, is round-off in both and has no relative error).
"""

import dataclasses

import numpy as np
import pytest
from conftest import default_config, merged

from granular import io
from granular import study as st
from granular.pipeline import run, steps
from granular.study import partials as pt
from granular.study.estimators import replicate_indices

RTOL = 1e-12


def _run(tmp_path, scene, **changes):
    cfg = st.resolve_config(merged(default_config(), {"fidelity": "closed_form", **changes}))
    files = steps.SceneFiles(*(str(tmp_path / f"{n}.nc") for n in run.SCENE_FILES))
    written = run.run_scene(cfg, scene, files, tmp_path, log=lambda line: None)
    ens = io.read_netcdf(files.ensemble)
    one_pass = st.sobol_indices(cfg, scene, ens[st.sobol_variables(cfg, scene)])
    return cfg, io.read_netcdf(files.sobol), one_pass, written


def assert_same_indices(new, old) -> float:
    """Every variable and attribute of ``new`` equals ``old``'s (floats to :data:`RTOL` of the variable's
    largest magnitude); returns the largest relative difference of an element above 1e-6 of it."""
    assert set(new.variables) == set(old.variables)
    for key, value in old.attrs.items():  # the file adds its provenance
        assert np.array_equal(np.ravel(new.attrs[key]), np.ravel(value)), key
    worst = 0.0
    for name in old.variables:
        a, b = old[name].values, new[name].values
        assert new[name].dims == old[name].dims and new[name].attrs == old[name].attrs, name
        if a.dtype.kind != "f":
            assert np.array_equal(a, b), name
            continue
        finite = np.isfinite(a)
        assert np.array_equal(finite, np.isfinite(b)), name
        if not finite.any():
            continue
        scale = np.abs(a[finite]).max()
        diff = np.abs(a[finite] - b[finite])
        assert diff.max() <= RTOL * scale, f"{name}: {diff.max()} > {RTOL} x {scale}"
        big = np.abs(a[finite]) > 1e-6 * scale
        if big.any():
            worst = max(worst, float((diff[big] / np.abs(a[finite][big])).max()))
    return worst


@pytest.mark.parametrize(
    ("scene", "shards", "replicates", "second_order", "wave_speed"),
    [
        ("erosion", 2, 2, False, "isothermal"),
        ("erosion", 3, 4, True, "isothermal"),
        ("deposition", 5, 4, True, ["isothermal", "isentropic"]),
        ("deposition", 4, 8, False, "isentropic"),
    ],
)
def test_indices_from_partials_equal_the_one_pass_ones(tmp_path, scene, shards, replicates, second_order, wave_speed):
    cfg, new, old, written = _run(
        tmp_path,
        scene,
        N=128,
        shards=shards,
        second_order=second_order,
        wave_speed=wave_speed,
        sobol={"replicates": replicates},
    )
    assert sum(p.parent.name == "partials" for p in written) == shards
    assert assert_same_indices(new, old) < RTOL


def test_dropped_blocks_are_counted_exactly_from_the_partials(tmp_path):
    # e above 0.640 crosses the validity limit tan(phi1) < k(e) at phi1 = 29 deg: some blocks drop
    box = {"e": {"distribution": "uniform", "lower": 0.55, "upper": 0.65}}
    cfg, new, old, _ = _run(tmp_path, "erosion", N=256, shards=3, invalid_samples="drop", parameters=box)
    assert 0 < new.attrs["n_blocks_dropped"] == old.attrs["n_blocks_dropped"]
    assert np.array_equal(new["n_base_used"].values, old["n_base_used"].values)
    assert_same_indices(new, old)


def test_a_refused_box_is_refused_in_the_same_words(tmp_path):
    """invalid_samples: refuse with invalid samples (the config refuses such a box, but the model can still
    fail in a sample): the partials' refusal names the same blocks and statuses as the ensemble's."""
    box = {"e": {"distribution": "uniform", "lower": 0.55, "upper": 0.65}}
    cfg, _, _, written = _run(tmp_path, "erosion", N=128, shards=2, invalid_samples="drop", parameters=box)
    refuse = dataclasses.replace(cfg, invalid_samples="refuse")
    parts = [io.read_netcdf(p) for p in written if p.parent.name == "partials"]
    ens = io.read_netcdf(tmp_path / "ensemble.nc")
    with pytest.raises(RuntimeError, match="Sobol' blocks hold invalid samples") as from_partials:
        st.partial_indices(refuse, "erosion", parts)
    with pytest.raises(RuntimeError) as one_pass:
        st.sobol_indices(refuse, "erosion", ens[st.sobol_variables(cfg, "erosion")])
    assert str(from_partials.value) == str(one_pass.value)


def test_the_default_adaptive_study_sharded(tmp_path):
    """The default study's fidelity (adaptive: the full model where it matters), sharded."""
    _, new, old, _ = _run(tmp_path, "erosion", fidelity="adaptive", N=64, shards=3, sobol={"replicates": 2})
    assert_same_indices(new, old)


@pytest.mark.parametrize("second_order", [False, True])
def test_sums_over_any_cut_of_the_blocks_give_the_one_pass_indices(second_order):
    """On an output of known structure (x0 x1 interaction, a mean far from zero): the same numbers
    wherever the shards' edges fall, even mid-quarter and one block wide."""
    rng = np.random.default_rng(7)
    D, N, R = 4, 64, 4
    step = 2 * D + 2 if second_order else D + 2
    x = rng.random((N, step))
    y = np.exp(2 * x) + 3 * x[:, :1] * x[:, 1:2] + 10.0
    keep = rng.random(N) > 0.1
    moments = (y[keep].mean(), y[keep].var())
    ref = replicate_indices(y.ravel(), D, second_order, R, 0.95, keep, moments)
    for edges in ([0, 64], [0, 10, 33, 64], [0, 5, 9, 40, 41, 64]):
        parts = [
            pt.shard_sums(y[a:b].ravel(), keep[a:b], a, N, R, D, second_order)
            for a, b in zip(edges[:-1], edges[1:], strict=True)
        ]
        full, _, mean, variance = pt.output_indices(pt.stack(parts), N, D, second_order, 0.95)
        np.testing.assert_allclose([mean, variance], moments, rtol=RTOL)
        for k, v in ref.items():
            if k != "constant":
                np.testing.assert_allclose(full[k], v, rtol=1e-11, atol=RTOL * np.nanmax(np.abs(v)))


def test_merged_moments_equal_one_pass_moments():
    rng = np.random.default_rng(3)
    x = rng.normal(5.0, 2.0, 1000)
    cuts = np.split(x, [0, 1, 17, 500, 999])  # an empty part and parts of one value
    n, mean, m2 = merge_moments_of(cuts)
    assert n == x.size
    np.testing.assert_allclose([mean, m2 / n], [x.mean(), x.var()], rtol=RTOL)


def merge_moments_of(parts):
    n = np.array([len(p) for p in parts])
    mean = np.array([p.mean() if len(p) else 0.0 for p in parts])
    m2 = np.array([np.square(p - p.mean()).sum() if len(p) else 0.0 for p in parts])
    return pt.merge_moments(n, mean, m2)


def test_a_partials_file_is_cf_clean(tmp_path, cf_check):
    *_, written = _run(
        tmp_path, "deposition", N=64, shards=2, second_order=True, wave_speed=["isothermal", "isentropic"]
    )
    cf_check(next(p for p in written if p.parent.name == "partials"))
