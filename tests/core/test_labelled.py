"""xarray in, xarray out: DataArray fields and angles broadcast by dim name, and the results carry the
dims and coordinates; checked against the numpy path on the same grid."""

import numpy as np
import pytest
import xarray as xr

import granular
from granular import Parameters, Scene

S_VALUES = np.logspace(7, 11, 4)
E_VALUES = np.array([0.55, 0.6, 0.62])
PHI1_VALUES = np.array([28.5, 29.0])


def _S():
    return xr.DataArray(S_VALUES, dims="S", coords={"S": S_VALUES}, attrs={"units": "1"})


def _e():
    return xr.DataArray(E_VALUES, dims="e")  # a dim without a coordinate


@pytest.mark.parametrize("fidelity", ["closed_form", "reduced", "full"])
def test_a_labelled_grid_equals_the_numpy_grid(fidelity):
    phi1 = xr.DataArray(PHI1_VALUES, dims="phi1", coords={"phi1": PHI1_VALUES})
    ts = granular.timescales(Scene.step(28.0, phi1), Parameters(S=_S(), e=_e()), fidelity=fidelity)
    # the same grid by position: e on axis 0, S on axis 1, phi1 on axis 2
    e, S, p1 = np.meshgrid(E_VALUES, S_VALUES, PHI1_VALUES, indexing="ij")
    plain = granular.timescales(Scene.step(28.0, p1), Parameters(S=S, e=e), fidelity=fidelity)
    assert set(ts.t_flow.dims) == {"S", "e", "phi1"}
    for name in plain.data_vars:
        got = ts[name].transpose("e", "S", "phi1").values
        np.testing.assert_array_equal(got, plain[name].values, err_msg=name)
    np.testing.assert_array_equal(ts.S.values, S_VALUES)
    np.testing.assert_array_equal(ts.phi1.values, PHI1_VALUES)
    assert "e" not in ts.coords  # no coordinate given, none invented


def test_results_select_and_plot_by_name():
    ts = granular.timescales(Scene.step(28.0, 27.0), Parameters(S=_S(), e=_e()))
    one = ts.t_flow.sel(S=S_VALUES[2]).isel(e=1)
    alone = granular.timescales(Scene.step(28.0, 27.0), Parameters(S=S_VALUES[2], e=E_VALUES[1]))
    assert float(one) == float(alone.t_flow)
    assert ts.t_d.dims == ts.status.dims == ts.valid.dims


def test_labelled_and_shared_dims_broadcast_once():
    """Two fields over the same dim are zipped along it, not crossed."""
    n = xr.DataArray(np.arange(5), dims="sample")
    p = Parameters(S=10.0 ** (7 + n), c_hat=0.3 + 0.1 * n)
    ts = granular.timescales(Scene.step(28.0, 29.0), p)
    assert ts.t_e.dims == ("sample",) and ts.t_e.size == 5
    plain = granular.timescales(
        Scene.step(28.0, 29.0), Parameters(S=10.0 ** (7 + np.arange(5)), c_hat=0.3 + 0.1 * np.arange(5))
    )
    np.testing.assert_array_equal(ts.t_e.values, plain.t_e.values)


def test_a_plain_array_beside_a_dataarray_is_refused_naming_both():
    with pytest.raises(TypeError, match=r"S is an array without dims beside the xarray.DataArray e"):
        Parameters(S=S_VALUES, e=_e())
    with pytest.raises(TypeError, match=r"phi1 is an array without dims beside the xarray.DataArray e"):
        granular.timescales(Scene.step(28.0, PHI1_VALUES), Parameters(e=_e()))


def test_different_coordinates_along_a_shared_dim_are_refused():
    other = xr.DataArray(S_VALUES, dims="S", coords={"S": S_VALUES * 2})
    with pytest.raises(ValueError, match="coordinates of .* differ along a shared dim"):
        granular.timescales(Scene.step(28.0, other / 1e11 + 28.1), Parameters(S=_S()))


def test_a_dataarray_out_of_range_is_refused_naming_the_field():
    with pytest.raises(ValueError, match=r"\bS\b"):
        Parameters(S=xr.DataArray([1e9, -1.0], dims="S"))
    with pytest.raises(ValueError, match="phi1"):
        Scene.step(28.0, xr.DataArray([29.0, 95.0], dims="phi1"))


def test_numpy_inputs_keep_their_dims():
    ts = granular.timescales(Scene.step(28.0, 29.0), Parameters(S=np.ones((2, 3)) * 1e9))
    assert ts.t_e.dims == ("sample_0", "sample_1") and not ts.coords
