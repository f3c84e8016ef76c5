"""Slopes as uncertain inputs: design, refusals, structural zeros and where the separation claim fails."""

from pathlib import Path

import numpy as np
import pytest
import yaml
from scipy.optimize import brentq

import granular
from granular import io, study

ROOT = Path(__file__).resolve().parents[2]


def config(scenes, parameters=None, **changes):
    with open(ROOT / "config" / "config.yaml") as f:
        cfg = yaml.safe_load(f)
    cfg.update({"N": 64, "shards": 2, "scenes": scenes, **changes})
    cfg["sobol"]["bootstrap"] = 30
    if parameters is not None:
        cfg["parameters"] = parameters
    return study.resolve_config(cfg)


EASE = {"kind": "step", "phi0": 28.0, "phi1": {"distribution": "uniform", "lower": 22.0, "upper": 27.5}}
STEEPEN = {"kind": "step", "phi0": 28.0, "phi1": {"distribution": "uniform", "lower": 28.5, "upper": 29.5}}


def chain(cfg, scene):
    samples = study.sample(cfg, scene)
    shards = [
        study.evaluate(cfg, scene, samples.isel(sample=study.shard_slice(cfg, i, scene)), audit_samples=samples)
        for i in range(cfg.shards)
    ]
    ensemble = study.gather(shards, samples.sizes["sample"])
    return samples, ensemble, study.sobol_indices(cfg, scene, ensemble), study.separation(cfg, scene, samples, ensemble)


def test_an_uncertain_angle_is_an_input_of_its_scene_only(tmp_path, cf_check):
    cfg = config({"ease": EASE, "fixed": {"kind": "step", "phi0": 28.0, "phi1": 27.0}})
    ease, fixed = study.sample(cfg, "ease"), study.sample(cfg, "fixed")
    assert study.problem(cfg, "ease")["names"][-2:] == ["phi1", "dummy"]
    assert "phi1" not in fixed and fixed.equals(study.sample(cfg))  # a fixed scene keeps its design
    assert ease["phi1"].attrs["units"] == "degree"
    assert 22.0 <= ease["phi1"].min() and ease["phi1"].max() <= 27.5
    samples, ens, sobol, sep = chain(cfg, "ease")
    assert "phi1" in ens and "phi1" in sobol["parameter"].values and "phi1" in sep["parameter"].values
    for name, ds in {"samples": samples, "ensemble": ens, "sobol": sobol, "separation": sep}.items():
        path = tmp_path / f"{name}.nc"
        io.write_netcdf(ds, path, provenance=study.provenance(cfg, "ease"))
        cf_check(path)


def test_a_regime_mixing_step_is_refused_naming_the_keys():
    mixed = {"kind": "step", "phi0": 28.0, "phi1": {"distribution": "uniform", "lower": 27.0, "upper": 29.0}}
    with pytest.raises(study.ConfigError, match=r"scenes\.mix\.phi1 .*overlaps scenes\.mix\.phi0.*one regime"):
        config({"mix": mixed})
    both = {
        "kind": "step",
        "phi0": {"distribution": "uniform", "lower": 27.0, "upper": 28.5},
        "phi1": {"distribution": "uniform", "lower": 28.0, "upper": 29.0},
    }
    with pytest.raises(study.ConfigError, match=r"scenes\.mix\.phi1 \(lower, upper\) = 28..29 deg overlaps"):
        config({"mix": both})


def test_a_phi1_range_beyond_k_is_refused_naming_the_key():
    steep = {"kind": "step", "phi0": 28.0, "phi1": {"distribution": "uniform", "lower": 28.5, "upper": 30.0}}
    with pytest.raises(study.ConfigError, match=r"dense limit.*parameters\.e\.upper.*scenes\.steep\.phi1\.upper"):
        config({"steep": steep})
    low = {"kind": "step", "phi0": 28.0, "phi1": {"distribution": "uniform", "lower": 21.0, "upper": 27.0}}
    with pytest.raises(study.ConfigError, match=r"arrests in part of the box.*scenes\.low\.phi1\.lower to above 21\.8"):
        config({"low": low})
    with pytest.raises(study.ConfigError, match=r"scenes\.bad\.phi1\.distribution = 'loguniform'"):
        config({"bad": {"kind": "from_rest", "phi1": {"distribution": "loguniform", "lower": 23.0, "upper": 29.0}}})


def test_structural_zeros_stay_exact_with_the_slope_uncertain():
    """t_e does not depend on c_hat or e (Eq. 28); t_d not on xi, S or Z (Eq. 32); with phi1 uncertain too."""
    cfg = config({"ease": EASE, "steepen": STEEPEN}, fidelity="reduced")
    st_e = chain(cfg, "steepen")[2]["ST"].sel(output="t_e")
    assert float(st_e.sel(parameter="c_hat")) == 0.0 and float(st_e.sel(parameter="e")) == 0.0
    assert float(st_e.sel(parameter="phi1")) > 0.01
    st_d = chain(cfg, "ease")[2]["ST"].sel(output="t_d").isel(wave_speed=0)
    for p in ("xi", "S", "Z"):
        assert float(st_d.sel(parameter=p)) == 0.0
    assert float(st_d.sel(parameter="phi1")) > 0.1


def test_the_exceedance_region_ends_at_the_root_of_the_reduced_model():
    """Only phi1 (and xi, which a deposition step ignores) uncertain: the claim fails for phi1 below the
    root phi1* of t_d / t_flow = threshold, found independently by brentq on the reduced model."""
    params = {"xi": {"distribution": "uniform", "lower": 0.0, "upper": 1.0}}
    cfg = config({"ease": EASE}, parameters=params, fidelity="reduced", N=128)
    samples, _, _, sep = chain(cfg, "ease")
    sep = sep.isel(wave_speed=0)
    thr = float(sep["threshold"])

    def excess(phi1):
        ts = granular.timescales(granular.Scene.step(28.0, phi1), fidelity="reduced")
        return float(ts["t_d"] / ts["t_flow"]) - thr

    root = brentq(excess, 22.0, 27.5, xtol=1e-10)
    phi1 = samples["phi1"].values
    lo, hi = float(sep["exceed_min"].sel(parameter="phi1")), float(sep["exceed_max"].sel(parameter="phi1"))
    assert lo == phi1.min()
    assert hi < root and not np.any((phi1 > hi) & (phi1 < root))  # the last sample below the root
    assert np.isclose(float(sep["fraction_above_threshold"]), np.mean(phi1 < root))
    assert not bool(sep["claim_holds"])
    # xi does not narrow the failing samples: their range is (nearly) its whole range
    assert float(sep["exceed_max"].sel(parameter="xi") - sep["exceed_min"].sel(parameter="xi")) > 0.9
    # the region: one box, phi1 below its last failing sample, every failure inside, none passing; xi
    # (which the deposition time ignores) has an indicator ST of exactly 0 and is not restricted
    box = sep.isel(box=0)
    assert bool(box["box_found"]) and not bool(sep["box_found"].isel(box=slice(1, None)).any())
    assert float(box["box_upper"].sel(parameter="phi1")) == hi and np.isnan(box["box_lower"].sel(parameter="phi1"))
    assert np.all(np.isnan(box["box_lower"].sel(parameter="xi"))) and np.isnan(box["box_upper"].sel(parameter="xi"))
    assert float(box["box_coverage"]) == 1.0 and float(box["box_density"]) == 1.0
    assert float(sep["failure_ST"].sel(parameter="xi")) == 0.0 and float(sep["failure_ST"].sel(parameter="phi1")) > 0.9
    assert (
        f"fails where phi1 < {hi:.4g} deg (the box holds 100 % of the failures; 100 % of its samples fail)"
        in (sep.attrs["verdict"])
    )
    assert "failure decided by phi1 (ST " in sep.attrs["verdict"] and "xi (" not in sep.attrs["verdict"]


def test_exceedance_is_nan_where_the_claim_holds():
    cfg = config({"steepen": STEEPEN}, fidelity="reduced")
    sep = chain(cfg, "steepen")[3]
    assert bool(sep["claim_holds"])
    assert np.all(np.isnan(sep["exceed_min"].values)) and np.all(np.isnan(sep["exceed_max"].values))


def test_the_ratio_against_the_slope_figure_shades_the_failing_region(tmp_path):
    import matplotlib

    matplotlib.use("Agg")
    from granular import plotting

    cfg = config({"ease": EASE}, fidelity="reduced")
    sep = chain(cfg, "ease")[3]
    fig = plotting.ratio_against_angle(sep)
    ax = fig.axes[0]
    assert ax.get_xlabel() == r"$\phi_1$ [°]"
    (span,) = [p for p in ax.patches if "exceeds" in str(p.get_label())]
    one = sep.isel(wave_speed=0)
    lo, hi = float(one["exceed_min"].sel(parameter="phi1")), float(one["exceed_max"].sel(parameter="phi1"))
    assert f"[{lo:.3g}, {hi:.3g}]" in span.get_label()
    path = io.write_figure(fig, tmp_path / "ratio_angle.png")
    assert path.stat().st_size > 10_000
