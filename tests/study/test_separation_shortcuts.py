"""The analyse stage's shortcuts give the numbers of the plain computations they replace, bit for bit:
the per-bin maxima in one pass, blocks and replicates from the row index, the Sobol' normalisation
passed in, S2's pair columns from one transpose."""

import numpy as np
import pytest

from granular import study
from granular.study import separation_check as sc
from granular.study.estimators import replicate_indices
from granular.study.separation_check import design_layout, equal_count_bins


def same_bits(a, b) -> bool:
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    return a.shape == b.shape and np.array_equal(a.view(np.uint64), b.view(np.uint64))


@pytest.fixture(scope="module")
def s2_design():
    cfg = study.resolve_config({**study.default_study().config(), "N": 256, "second_order": True})
    return cfg, study.sample(cfg, "erosion")


def plain_bins(samples, names, valid, r, nb):
    """The per-bin maxima by their definition: np.quantile edges, a bin per value, a max per bin."""
    lo, hi, mx = (np.empty((len(names), nb)) for _ in range(3))
    for i, n in enumerate(names):
        x = samples[n].values[valid]
        edges = np.quantile(x, np.linspace(0, 1, nb + 1))
        which = np.clip(np.searchsorted(edges, x, side="right") - 1, 0, nb - 1)
        lo[i], hi[i] = edges[:-1], edges[1:]
        mx[i] = [r[which == b].max() if np.any(which == b) else -np.inf for b in range(nb)]
    return lo, hi, mx


@pytest.mark.parametrize("n_invalid", [0, 37])
def test_equal_count_bins_are_the_plain_ones(s2_design, n_invalid):
    cfg, samples = s2_design
    rng = np.random.default_rng(n_invalid)
    n = samples.sizes["sample"]
    valid = np.ones(n, dtype=bool)
    valid[rng.choice(n, n_invalid, replace=False)] = False
    names = list(cfg.inputs("erosion"))
    r = rng.random(int(valid.sum()))
    got, want = equal_count_bins(samples, names, valid, r, 10), plain_bins(samples, names, valid, r, 10)
    for g, w in zip(got, want, strict=True):
        assert same_bits(g, w)


def test_the_layout_is_the_designs_block_and_replicate(s2_design):
    cfg, samples = s2_design
    step, R = design_layout(samples)
    rows = np.arange(samples.sizes["sample"])
    assert (step, R) == (cfg.block_size("erosion"), cfg.sobol.R) and R > 1
    assert np.array_equal(samples["block"].values, rows // step)
    assert np.array_equal(samples["replicate"].values, rows // step // (cfg.N // R))
    assert design_layout(samples.isel(sample=slice(0, step * 4))) is None  # rows of a design, not all of it
    assert design_layout(samples.drop_attrs()) is None


def test_drops_and_the_fraction_from_the_layout_equal_those_from_the_variables(s2_design):
    cfg, samples = s2_design
    rng = np.random.default_rng(5)
    n = samples.sizes["sample"]
    valid = rng.random(n) > 0.01
    ratio = np.where(valid, rng.random(n) * 2, np.nan)
    bare = samples.drop_vars(["block", "replicate"])
    assert sc.dropped_blocks(valid, bare) == sc.dropped_blocks(valid, samples) > 0
    # by definition: the blocks holding an invalid row
    assert sc.dropped_blocks(valid, bare) == len(set(samples["block"].values[~valid]))
    got, want = sc.fraction_above(ratio, valid, 1.0, bare, 0.95), sc.fraction_above(ratio, valid, 1.0, samples, 0.95)
    assert same_bits(got, want) and np.isfinite(got[1])
    assert got[0] == np.sum(valid & (ratio > 1.0)) / np.sum(valid)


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
