"""What the outputs say about themselves (issue 16): dropped designs said out loud, transforms visible,
a verdict that says 'everywhere', and the fraction above the threshold with an interval that is a claim."""

import numpy as np
import pytest
from conftest import default_config, merged

from granular import plotting, study
from granular.study.separation_partials import fraction_above


def config(**changes) -> study.Study:
    base = merged(default_config(), {"N": 64, "shards": 1, "fidelity": "reduced", "sobol": {"replicates": 2}})
    return study.resolve_config(merged(base, changes))


def chain(cfg: study.Study, scene: str):
    samples = study.sample(cfg, scene)
    ens = study.gather([study.evaluate(cfg, scene, samples)], samples.sizes["sample"])
    return samples, study.sobol_indices(cfg, scene, ens), study.separation(cfg, scene, samples, ens)


@pytest.fixture(scope="module")
def dropped():
    """A box reaching e = 0.68, where tan 29 deg >= k(e) in part of it: blocks dropped."""
    e = {"distribution": "uniform", "lower": 0.55, "upper": 0.68}
    return chain(config(invalid_samples="drop", parameters={"e": e}), "erosion")


def test_a_half_dropped_design_is_said_in_every_output(dropped):
    """Item 4: a log line and a figure title were the only signs, and the verdict said 'over N valid samples'."""
    samples, sob, sep = dropped
    valid = ~np.isin(samples["block"].values, np.unique(samples["block"].values[~sep["valid"].values]))
    n_dropped = int(64 - np.unique(samples["block"].values[valid]).size)
    assert n_dropped > 0.05 * 64  # the case is one the flag is for
    assert int(sob["n_blocks_dropped"]) == int(sep["n_blocks_dropped"]) == n_dropped
    assert float(sob["dropped_fraction"]) == float(sep["dropped_fraction"]) == n_dropped / 64
    assert bool(sob["indices_biased"])
    text = f"{n_dropped} of 64 Sobol' blocks dropped ({100 * n_dropped / 64:.1f} %: indices biased)"
    assert text in study.verdict(sep)
    for fig in (plotting.sobol_indices(sob), plotting.ratio_distribution(sep)):
        assert text in fig.get_suptitle()


def test_no_drop_no_flag():
    _, sob, sep = chain(config(), "erosion")
    assert int(sob["n_blocks_dropped"]) == 0 and not bool(sob["indices_biased"])
    assert "dropped" not in study.verdict(sep)


def test_a_transform_is_visible_in_names_and_titles():
    """Item 5: with sobol.transform: log10 the outputs, long_name and titles still said t_e / t_flow."""
    _, sob, _ = chain(config(sobol={"transform": "log10"}), "erosion")
    names = sob["output"].values.tolist()
    assert names and all(n.startswith("log10_") for n in names) and "log10_t_e_over_t_flow" in names
    assert "log10" in sob["output"].attrs["long_name"]
    assert "log10 of each output" in plotting.sobol_indices(sob).get_suptitle()
    ind = plotting.sobol_indices(sob)
    assert any(r"\log_{10}\,(t_\mathrm{flow})" in ax.get_title() for ax in ind.axes)


def test_a_claim_failing_in_every_sample_says_everywhere():
    """Item 7: 'fails for' listed every input's whole range when every sample failed."""
    _, _, sep = chain(config(separation={"threshold": 1e-9}), "erosion")
    line = study.verdict(sep)
    assert float(sep["fraction_above_threshold"]) == 1.0
    assert "claim FAILS: fails everywhere (in all" in line and "fails for" not in line


def test_the_fraction_above_has_an_interval_from_the_replicates():
    _, _, sep = chain(config(scenes={"ease": default_config()["scenes"]["ease"]}), "ease")
    frac = sep["fraction_above_threshold"].isel(wave_speed=0)
    half = sep["fraction_above_threshold_conf"].isel(wave_speed=0)
    assert 0 < float(frac) < 1 and 0 < float(half) < 0.5
    assert f"{100 * float(frac):.2f} ± {100 * float(half):.2f} %" in study.verdict(sep)


@pytest.mark.statistical
@pytest.mark.parametrize("N", [256, 2048])
def test_the_fraction_interval_covers_the_truth_as_often_as_it_says(N):
    """The interval is a claim: over 100 seeds, P(x1 + x2 > 1.2) = 0.32 for uniform x1, x2 (and a third
    input that does not enter), estimated on the rows of a replicated Saltelli design like the study's."""
    truth, R, hits, halves, errors = 0.5 * 0.8**2, 4, 0, [], []
    for seed in range(100):
        U = study.unit_design(["x1", "x2", "x3"], N, seed=seed, replicates=R)
        above = (U[:, 0] + U[:, 1] > 1.2).reshape(R, -1)  # the replicates are contiguous runs of rows
        est, half = fraction_above(above.sum(axis=1), np.full(R, above.shape[1]), 0.95)
        hits += abs(est - truth) <= half
        halves.append(half)
        errors.append(est - truth)
    rms = float(np.sqrt(np.mean(np.square(errors))))
    assert 0.88 <= hits / 100 <= 1.0, hits
    assert np.mean(halves) / (1.96 * rms) < 3.0  # not several times wider than the real error
