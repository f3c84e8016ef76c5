"""Scenes from the config: one of each kind (step, from_rest, arrest) checked when the config is read and
run as the workflow's rules run them (granular.pipeline.steps) at N = 2^5."""

import copy
from pathlib import Path

import netCDF4
import numpy as np
import pytest
import yaml
from snakemake.utils import validate

from granular import io, study
from granular.pipeline import steps

ROOT = Path(__file__).resolve().parents[2]
SCHEMA = str(ROOT / "workflow" / "schemas" / "config.schema.json")
SCENES = {
    "steepen": {"kind": "step", "phi0": 28.0, "phi1": 29.0},
    "start": {"kind": "from_rest", "phi1": 28.85},
    "stop": {"kind": "arrest", "phi0": 28.0, "phi1": 21.0},
}
ALPHA = {"distribution": "uniform", "lower": 0.385, "upper": 0.42}  # tan 21 deg = 0.3839 < alpha < tan 28 deg


def base():
    with open(ROOT / "config" / "config.yaml") as f:
        cfg = yaml.safe_load(f)
    cfg.update(study="kinds", N=32, shards=2, fidelity="adaptive", scenes=copy.deepcopy(SCENES))
    cfg["sobol"]["bootstrap"] = 20
    cfg["sobol"]["replicates"] = 2  # N / R >= 8 base rows per replicate
    cfg["parameters"]["alpha"] = dict(ALPHA)
    return cfg


@pytest.fixture(scope="module")
def results(tmp_path_factory, scene_steps):
    """The study's scripts, rule by rule, for every scene; returns the results directory and the verdict."""
    cfg = base()
    validate(copy.deepcopy(cfg), SCHEMA)
    out = tmp_path_factory.mktemp("kinds")
    paths = [str(scene_steps(cfg, scene, out / scene)[-1]) for scene in SCENES]
    lines = []
    steps.verdict(paths, str(out / "verdict.txt"), fail=False, log=lines.append)
    return out, lines


def test_every_kind_is_read_and_checked(results):
    cfg = study.resolve_config(base())
    kinds = {name: sc.scene.kind for name, sc in cfg.scenes.items()}
    assert kinds == {"steepen": "step", "start": "from_rest", "stop": "arrest"}
    assert all(study.validity_problems(cfg, name) == [] for name in cfg.scenes)


@pytest.mark.parametrize(
    ("change", "message"),
    [
        (lambda c: c["scenes"]["start"].update(phi0=28.0), r"scenes.start.phi0: a from_rest scene takes no phi0"),
        (lambda c: c["scenes"]["stop"].pop("phi0"), r"scenes.stop.phi0 is missing"),
        (lambda c: c["scenes"]["stop"].update(phi1=30.0), r"scenes.stop: .*arrest scene needs the slope to ease"),
        # tan 23 deg = 0.4245 > alpha.lower: part of the box keeps flowing
        (lambda c: c["scenes"]["stop"].update(phi1=23.0), r"scenes.stop: .*does not arrest.*parameters.alpha.lower"),
        # tan 22 deg = 0.404 inside the alpha box of a step: part of the box arrests
        (
            lambda c: c["scenes"].update(ease={"kind": "step", "phi0": 28.0, "phi1": 22.0}),
            r"scenes.ease: .*kind: arrest",
        ),
        (lambda c: c["scenes"]["steepen"].update(phi1=30.5), r"scenes.steepen: .*dense limit.*parameters.e.upper"),
        (lambda c: c["scenes"]["start"].update(phi1=91.0), r"scenes.start: .*0 < phi1 < 90"),
    ],
)
def test_wrong_scene_names_the_key(change, message):
    cfg = base()
    change(cfg)
    with pytest.raises(study.ConfigError, match=message):
        study.resolve_config(cfg)


def test_a_box_crossing_the_dense_limit_runs_when_dropping_is_asked():
    cfg = base()
    cfg["scenes"]["steepen"]["phi1"] = 30.5
    cfg["invalid_samples"] = "drop"
    assert study.validity_problems(study.resolve_config(cfg), "steepen")


def test_outputs_a_scene_cannot_have_are_absent(results):
    out, _ = results
    ens = {s: io.read_netcdf(out / s / "ensemble.nc") for s in SCENES}
    for s in ("steepen", "start"):  # erosion scenes: no deposition, no arrest, no wave speed
        assert {"t_e", "A_e", "eroded_depth", "tau_lin"} <= set(ens[s].data_vars)
        assert not {"t_d", "A_d", "deposit", "t_arrest"} & set(ens[s].data_vars)
        assert "wave_speed" not in ens[s].dims and "wave_speed" not in ens[s].attrs
        with netCDF4.Dataset(out / s / "sobol.nc") as nc:
            assert "wave_speed" not in nc.ncattrs()
    stop = ens["stop"]
    assert {"t_d", "deposit", "t_arrest"} <= set(stop.data_vars)
    assert not {"t_e", "tau_lin", "eroded_depth"} & set(stop.data_vars)
    assert list(stop["wave_speed"].values) == ["isothermal"] and stop.attrs["wave_speed"] == "isothermal"
    for s, e in ens.items():
        for name in e.data_vars:  # nothing is NaN without a reason: full-model-only fields aside
            if name not in ("t_bed",):
                assert np.all(np.isfinite(e[name].values.astype(float))), (s, name)


def test_each_file_records_the_effects_that_produced_it(results):
    out, _ = results
    for s in SCENES:
        ens = io.read_netcdf(out / s / "ensemble.nc")
        effects = ens.attrs["effects"].split(", ")
        erosion = s != "stop"
        assert ("erosion_wave" in effects) == erosion
        assert ("deposition_wave[isothermal]" in effects) == (not erosion)
        assert {"sidewall_friction", "slow_manifold", "bed_dynamics"} <= set(effects)
        # the full model's own count of right-hand-side evaluations: the other wave never ran
        assert (ens.attrs["n_eval_deposition"] == 0) == erosion and (ens.attrs["n_eval_erosion"] == 0) != erosion
        for name in ("sobol", "separation"):
            assert io.read_netcdf(out / s / f"{name}.nc").attrs["effects"] == ens.attrs["effects"]


def test_arrest_reports_the_arrest_time_and_the_deposit(results):
    out, _ = results
    ens = io.read_netcdf(out / "stop" / "ensemble.nc").sel(wave_speed="isothermal")
    assert np.all(ens["status"].values == 1)  # arrests
    # the whole layer is deposited: H_inf = 0 and the deposit is the flow depth before the step
    np.testing.assert_array_equal(ens["H_inf"].values, 0.0)
    np.testing.assert_allclose(ens["deposit"].values, ens["H0"].values, rtol=0, atol=0)
    assert np.all(ens["t_arrest"].values > ens["t_flow"].values)
    sob = io.read_netcdf(out / "stop" / "sobol.nc")
    assert "t_arrest" in sob["output"].values and "tau_lin" not in sob["output"].values


def test_from_rest_starts_from_rest(results):
    out, _ = results
    ens = io.read_netcdf(out / "start" / "ensemble.nc")
    samples = io.read_netcdf(out / "start" / "samples.nc")
    np.testing.assert_array_equal(ens["q0"].values, 0.0)
    np.testing.assert_array_equal(ens["H0"].values, 0.0)
    # tan phi0 = alpha per sample: the eroded depth is the whole final depth
    np.testing.assert_array_equal(ens["eroded_depth"].values, ens["H_inf"].values)
    assert np.ptp(samples["alpha"].values) > 0


def test_verdict_has_a_line_per_scene_with_the_audit(results):
    _, lines = results
    assert len(lines) == 4 and lines[-1].startswith("separation claim")
    for line, label in zip(lines, ("step 28 -> 29", "from rest to 28.85", "arrest 28 -> 21"), strict=False):
        assert line.startswith(label) and "full model on" in line
    # the arrest scene's wave is not short against t_flow (t_d / t_flow > 0.01): the full model ran everywhere
    assert "ratio_above_threshold" in lines[2] and "(100.00 %" in lines[2]
    assert "claim FAILS" in lines[2] and "claim HOLDS" in lines[0] and "claim HOLDS" in lines[1]
