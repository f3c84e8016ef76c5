"""The CF tables: one entry per variable a builder writes, attributes in the order long_name, units,
scale, definition, then the caller's."""

import numpy as np
import pytest

import granular
from granular import Scene, cf, paper


def test_a_model_scale_is_written_as_units_1_with_the_scale_beside_it():
    assert cf.attrs("t_flow") == {
        "long_name": "flux relaxation time, in units of (d/g)^(1/2)",
        "units": "1",
        "scale": "(d/g)^(1/2)",
        "definition": cf.DEFINITIONS["t_flow"],
    }
    assert list(cf.attrs("H0", comment="x")) == ["long_name", "units", "scale", "definition", "comment"]
    assert cf.attrs("n_steps") == {"long_name": cf.VARIABLES["n_steps"].long_name, "units": "1"}
    assert cf.attrs("status") == {"long_name": "validity status of the sample"}  # a flag variable: no units
    assert cf.Variable("slope", "degree").attrs() == {"long_name": "slope", "units": "degree"}


def test_fields_are_filled_and_extra_attributes_override():
    got = cf.attrs("ratio_at_repose", paper.curves.VARIABLES, fill={"ws": "isentropic"})
    assert got == {
        "long_name": "t_d / t_flow at the angle of repose, isentropic",
        "units": "1",
        "definition": "the limit as tan phi1 -> alpha (a thin final flow)",
    }
    assert cf.attrs("q0", long_name="other")["long_name"] == "other, in units of d (g d)^(1/2)"  # it names the scale
    dims, values, a = cf.var("q0", ("sample",), np.zeros(2))
    assert dims == ("sample",) and a["scale"] == "d (g d)^(1/2)"


def test_an_unknown_name_is_refused_naming_the_table():
    with pytest.raises(KeyError, match="no CF metadata for variable 'q_final'.*q0, H0"):
        cf.attrs("q_final")


@pytest.mark.parametrize("fidelity", ["closed_form", "reduced"])
def test_every_timescales_variable_is_in_the_table(fidelity):
    for scene in (Scene.step(28.0, 29.0), Scene.step(28.0, 27.0), Scene.arrest(28.0, 21.0)):
        ds = granular.timescales(scene, fidelity=fidelity)
        for name in ds.data_vars:
            flags = {k: v for k, v in ds[name].attrs.items() if k.startswith("flag_")}
            assert ds[name].attrs == cf.attrs(name, **flags)


def test_each_fig3_curve_keeps_the_definition_of_the_time_scale_it_shows():
    for name, (_, _, _, quantity) in paper.curves.TIMESCALE_CURVES.items():
        assert paper.curves.TIMESCALE_VARIABLES[name].definition == cf.DEFINITIONS[quantity]


def test_fig3_closed_form_curves_equal_one_call_per_slope():
    """The vectorised Fig. 3 (one timescales call per wave speed) gives the scalar loop's bits."""
    ds = paper.timescale_curves(n=5, with_full=False)
    for name in ("t_e", "t_d", "t_d_isentropic"):
        side, ws, fid, quantity = paper.curves.TIMESCALE_CURVES[name]
        for i, phi1 in enumerate(ds[f"phi1_{side}"].values):
            one = granular.timescales(Scene.step(28.0, float(phi1)), wave_speed=ws, fidelity=fid)
            assert ds[name].values[i] == float(one[quantity])
