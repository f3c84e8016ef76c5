"""sobol.outputs: which outputs get Sobol' indices. Adding outputs leaves the standard ones as they are,
the new ones obey the model's structure, and names no scene can have are refused."""

import copy

import numpy as np
import pytest
import xarray as xr
from conftest import ROOT, default_config, run_scene_steps
from snakemake.exceptions import WorkflowError
from snakemake.utils import validate

from granular import study

SCHEMA = str(ROOT / "workflow" / "schemas" / "config.schema.json")


def _cfg(**sobol):
    cfg = default_config()
    cfg.update(N=256, fidelity="reduced")
    cfg["sobol"].update(sobol)
    return cfg


@pytest.fixture(scope="module")
def erosion_runs(tmp_path_factory):
    out = {}
    for label, outputs in (("standard", "standard"), ("more", ["standard", "q_inf", "bed_change"])):
        where = tmp_path_factory.mktemp(label)
        with xr.open_dataset(run_scene_steps(_cfg(outputs=outputs), "erosion", where)[-2]) as ds:
            out[label] = ds.load()
    return out


def test_extra_outputs_leave_the_standard_ones_bit_for_bit(erosion_runs):
    std, more = erosion_runs["standard"], erosion_runs["more"]
    assert list(more.output.values) == [*std.output.values, "q_inf", "eroded_depth"]
    for name in ("S1", "ST", "S1_conf", "ST_conf"):
        np.testing.assert_array_equal(more[name].sel(output=std.output.values).values, std[name].values, err_msg=name)


def test_the_steady_states_do_not_see_the_bed_parameters(erosion_runs):
    """q_inf is a steady state of the flow: the bed's stiffness parameters xi, S and Z cannot act on it,
    so their indices are exactly zero, while the flow's e and c_hat carry it. The eroded depth
    H_inf - H0 depends on the slopes and alpha alone, all fixed here: constant up to round-off, so
    the study reports it constant, every index 0 (not indices of round-off noise)."""
    more = erosion_runs["more"]
    st = more.ST.sel(output="q_inf")
    assert all(float(st.sel(parameter=p)) == 0.0 for p in ("xi", "S", "Z")), st.values
    assert float(st.sel(parameter="e")) + float(st.sel(parameter="c_hat")) > 0.5
    assert bool(more.constant_output.sel(output="eroded_depth"))
    assert not more.constant_output.sel(output=["t_e", "t_flow", "q_inf"]).any()
    for name in ("S1", "ST", "S1_conf", "ST_conf"):
        assert np.all(more[name].sel(output="eroded_depth").values == 0.0), name


def test_round_off_alone_is_constant():
    from granular.study import estimators as sobol

    rng = np.random.default_rng(1)
    depth = 11.727487910410442 * (1 + rng.integers(-3, 4, 1000) * np.finfo(float).eps)
    assert sobol.is_constant(depth) and sobol.is_constant(np.full(5, -2.0))
    assert not sobol.is_constant(depth * (1 + 1e-12 * rng.standard_normal(1000)))


@pytest.mark.parametrize(
    ("outputs", "message"),
    [
        (["t_bed"], "'t_bed' is an output of no scene of this study .* fidelity: full"),
        (["t_arrest"], "'t_arrest' is an output of no scene"),
        (["t_flow", "unknown"], r"sobol.outputs = 'unknown' is not one of"),
    ],
)
def test_outputs_no_scene_has_are_refused(outputs, message):
    with pytest.raises(study.ConfigError, match=message):
        study.resolve_config(_cfg(outputs=outputs))


def test_the_schema_refuses_an_unknown_output_and_takes_the_known_ones():
    validate(copy.deepcopy(_cfg(outputs=["standard", "q_inf"])), SCHEMA)
    with pytest.raises(WorkflowError):
        validate(_cfg(outputs=["standard", "nonsense"]), SCHEMA)


def test_t_wave_names_each_scenes_own_wave_time():
    s = study.resolve_config(_cfg(outputs=["t_wave", "t_wave_over_t_flow", "bed_change"]))
    names = {n: [o.name for o in study.scene_outputs(s.scene(n).scene, "reduced", "none", s.sobol.outputs)]
             for n in ("erosion", "deposition")}  # fmt: skip
    assert names == {
        "erosion": ["t_e", "t_e_over_t_flow", "eroded_depth"],
        "deposition": ["t_d", "t_d_over_t_flow", "deposit"],
    }
