"""The analyse stage's shortcuts give the numbers of the plain computations they replace, bit for bit:
the per-bin maxima in one pass, blocks and replicates from the row number, the Sobol' normalisation
passed in, S2's pair columns from one transpose."""

import numpy as np
import pytest
import xarray as xr

from granular import study
from granular.study import separation_partials as sp
from granular.study.estimators import replicate_indices


def same_bits(a, b) -> bool:
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    return a.shape == b.shape and np.array_equal(a.view(np.uint64), b.view(np.uint64))


@pytest.fixture(scope="module")
def s2_design():
    cfg = study.resolve_config({**study.default_study().config(), "N": 256, "second_order": True})
    return cfg, study.sample(cfg, "erosion")


def summary_of(cfg, samples, ratio, valid):
    """The separation summary of a design whose ratio t_e / t_flow is ``ratio`` (valid where ``valid``)."""
    ens = xr.Dataset(
        {
            "t_e": ("sample", np.where(valid, ratio, 1.0)),
            "t_flow": ("sample", np.ones(ratio.size)),
            "valid": ("sample", valid),
            "status": ("sample", np.where(valid, 0, 3).astype(np.int8)),
        }
    )
    return sp.summarise(cfg, "erosion", samples, ens, indicator=True)


@pytest.mark.parametrize("n_invalid", [0, 37])
def test_the_per_bin_maxima_are_the_plain_ones(s2_design, n_invalid):
    """np.maximum.at over the rows gives each bin's maximum by its definition: a max over the rows in it."""
    cfg, samples = s2_design
    rng = np.random.default_rng(n_invalid)
    n = samples.sizes["sample"]
    valid = np.ones(n, dtype=bool)
    valid[rng.choice(n, n_invalid, replace=False)] = False
    ratio = rng.random(n)
    s = summary_of(cfg, samples, ratio, valid)
    for i, name in enumerate(cfg.inputs("erosion")):
        lo, hi = cfg.input_distribution("erosion", name).bounds
        levels = np.linspace(0, 1, cfg.separation.bins + 1)
        log = cfg.input_spec("erosion", name)["distribution"] == "loguniform"  # S; the others uniform
        edges = lo * (hi / lo) ** levels if log else lo + (hi - lo) * levels
        x = samples[name].values
        last = cfg.separation.bins - 1
        inside = [(x >= a) & ((x < b) | (k == last)) for k, (a, b) in enumerate(zip(edges, edges[1:], strict=False))]
        want = [ratio[valid & m].max() if (valid & m).any() else -np.inf for m in inside]
        np.testing.assert_allclose(sp.study_bin_edges(cfg, "erosion")[i], edges, rtol=1e-12)
        assert same_bits(s.bin_max[i], want), name


def test_drops_and_the_fraction_per_replicate_are_those_of_the_designs_variables(s2_design):
    """Blocks and replicates from the row number equal the design's ``block`` and ``replicate``."""
    cfg, samples = s2_design
    rng = np.random.default_rng(5)
    n = samples.sizes["sample"]
    valid = rng.random(n) > 0.01
    ratio = rng.random(n) * 2
    s = summary_of(cfg, samples, ratio, valid)
    assert s.n_blocks_dropped == len(set(samples["block"].values[~valid])) > 0
    rep = samples["replicate"].values
    above = valid & (ratio > cfg.separation.threshold)
    assert np.array_equal(s.above_per_replicate, [np.sum(above[rep == r]) for r in range(cfg.sobol.R)])
    assert np.array_equal(s.valid_per_replicate, [np.sum(valid[rep == r]) for r in range(cfg.sobol.R)])
    frac, half = sp.fraction_above(s.above_per_replicate, s.valid_per_replicate, 0.95)
    assert frac == np.sum(above) / np.sum(valid) and np.isfinite(half)


def test_audit_variables_are_read_only_with_an_audit(s2_design):
    cfg, _ = s2_design
    reduced = ["t_e", "t_flow", "valid", "status", "fidelity_used", "tau_lin"]
    assert study.separation_variables(cfg, "erosion", reduced) == ["t_e", "t_flow", "valid", "status"]
    adaptive = [*reduced, "t_flow_reduced", "full_reason", "t_bed", "bed_lags"]
    assert study.separation_variables(cfg, "erosion", adaptive) == [
        "t_e",
        "t_flow",
        "valid",
        "status",
        "fidelity_used",
        "t_flow_reduced",
        "full_reason",
        "t_bed",
        "bed_lags",
    ]


def gathered_s2_numerators(y, D):
    """The closed S2 effects as the estimator wrote them before: both pair columns gathered, one mean per row."""
    js, ks = np.triu_indices(D, 1)
    A, B = y[:, 0], y[:, -1]
    return np.mean(y.T[D + 1 + js] * y.T[1 + ks], axis=-1) - np.mean(A * B)


@pytest.mark.parametrize("dropped", [0, 9])
def test_replicate_indices_with_the_callers_moments_and_one_transpose(dropped):
    D, N, R = 4, 512, 4
    step = 2 * D + 2
    rng = np.random.default_rng(dropped)
    Y = rng.standard_normal(N * step) + 3.0
    keep = np.ones(N, dtype=bool)
    keep[rng.choice(N, dropped, replace=False)] = False
    kept = Y.reshape(N, step)[keep]
    plain = replicate_indices(Y, D, True, R, 0.95, keep)
    passed = replicate_indices(Y, D, True, R, 0.95, keep, moments=(float(kept.mean()), float(kept.var())))
    assert plain.keys() == passed.keys()
    assert all(same_bits(plain[k], passed[k]) for k in plain if k != "constant")
    # replicate 0's S2 from the gathered formula, normalised as the estimator normalises
    y = (Y.reshape(R, N // R, step)[0][keep.reshape(R, -1)[0]] - kept.mean()) / kept.std()
    js, ks = np.triu_indices(D, 1)
    s1 = np.mean(y[:, -1:] * (y[:, 1 : D + 1] - y[:, :1]), axis=0)
    s2 = gathered_s2_numerators(y, D) - s1[js] - s1[ks]
    den = np.var(np.r_[y[:, 0], y[:, -1]])
    assert same_bits(plain["S2_replicate"][0][js, ks], s2 / den)


def test_indices_of_a_strided_output_are_those_of_its_copy():
    names, N = ["a", "b", "c", study.DUMMY], 256
    X = study.unit_design(names, N, second_order=True, seed=3, replicates=4)
    Y = np.stack([np.sin(6 * X[:, 0]) + X[:, 1] * X[:, 2], X[:, 0]], axis=1)  # column 0 is a strided view
    kw = dict(second_order=True, interval="replicates", replicates=4)
    strided = study.indices_dataset({"y": Y[:, 0]}, names, N, **kw)
    copied = study.indices_dataset({"y": Y[:, 0].copy()}, names, N, **kw)
    for name, var in copied.data_vars.items():
        if var.dtype.kind == "f":
            assert same_bits(strided[name].values, var.values), name
        else:
            assert np.array_equal(strided[name].values, var.values), name
