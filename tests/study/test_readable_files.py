"""The files read as they are for a reader without the package (ncdump, plain xarray, a default plot):

* every long_name names a quantity and its scale and nothing else (``long_name_problems``): rules,
  masks and codes are in ``comment``, ``valid_min``/``valid_max``/``allowed_range`` or ``definition``,
  and no attribute repeats its own name (``distribution = "distribution = ..."``);
* every file says in ``how_to_open`` how to get its labels as indexed dimensions, and the plain-xarray
  call it gives works; ``engine="granular"`` (the package's xarray backend) gives them too, the same
  values as :func:`granular.io.read_netcdf`, and combines scenes along a labelled ``scene``;
* a default ``.plot()`` of the main variables keeps its axis labels inside matplotlib's default figure.

One small study (four scene kinds, adaptive fidelity, S2, one wave speed) is written once for the module.
"""

import re

import numpy as np
import pytest
import xarray as xr
from conftest import long_name_problems

from granular import io

SCENES = {
    "steepen": {"kind": "step", "phi0": 28.0, "phi1": 29.0},
    "ease": {"kind": "step", "phi0": 28.0, "phi1": 27.0},
    "start": {"kind": "from_rest", "phi1": 28.85},
    "stop": {"kind": "arrest", "phi0": 28.0, "phi1": 21.0},
}


@pytest.fixture(scope="module")
def files(tmp_path_factory, tiny_config, scene_steps):
    """{scene: {kind: path}} of samples, ensemble, sobol and separation (one shard: no shard files)."""
    cfg = tiny_config(N=16, shards=1, second_order=True, scenes=SCENES)
    out = tmp_path_factory.mktemp("readable")
    return {scene: {p.stem: p for p in scene_steps(cfg, scene, out / scene)} for scene in SCENES}


def _every_file(files):
    return [path for kinds in files.values() for path in kinds.values()]


# --------------------------------------------------------------------------- long_name: a name and a scale


def test_every_long_name_of_every_file_names_a_quantity_and_its_scale(files):
    import netCDF4

    problems = []
    for path in _every_file(files):
        with netCDF4.Dataset(path) as nc:
            for name, var in nc.variables.items():
                for why in long_name_problems(var.getncattr("long_name") if "long_name" in var.ncattrs() else ""):
                    problems.append(f"{path.parent.name}/{path.name}:{name}: {why}")
    assert not problems, "\n".join(problems)


def test_no_attribute_repeats_its_own_name(files):
    """``S:distribution = "distribution = loguniform, ..."`` said its name twice."""
    import netCDF4

    repeats = []
    for path in _every_file(files):
        with netCDF4.Dataset(path) as nc:
            for holder in (nc, *nc.variables.values()):
                for key in holder.ncattrs():
                    value = holder.getncattr(key)
                    if isinstance(value, str) and re.match(rf"{re.escape(key)}\s*[=:]", value):
                        repeats.append(f"{path.name}:{getattr(holder, 'name', '')}:{key} = {value[:60]!r}")
    assert not repeats, "\n".join(repeats)


def test_the_design_keeps_the_allowed_range_beside_the_name(files):
    samples = io.read_netcdf(files["steepen"]["samples"])
    S, e, xi = samples["S"].attrs, samples["e"].attrs, samples["xi"].attrs
    assert S["long_name"] == "grain shear modulus, in units of rho_s g d" and S["scale"] == "rho_s g d"
    assert S["allowed_range"] == "0 < S < inf (finite)" and S["valid_min"] == 0.0 and "valid_max" not in S
    assert (e["valid_min"], e["valid_max"], e["allowed_range"]) == (0.0, 1.0, "0 < e < 1")
    assert xi["long_name"] == "transverse contact stiffness" and xi["comment"] == "0 perfect slip, 1 perfect stick"
    assert S["distribution"].startswith("loguniform, lower = ")
    for name in ("S", "e", "xi"):  # no value of the design lies outside what CF readers take as valid
        v = samples[name]
        assert float(v.min()) >= v.attrs["valid_min"] and float(v.max()) <= v.attrs.get("valid_max", np.inf)


def test_masks_and_codes_moved_to_comments(files):
    ens = io.read_netcdf(files["ease"]["ensemble"])
    assert ens["t_bed"].attrs["long_name"] == "time for the bed to first reach mu_b = alpha, in units of (d/g)^(1/2)"
    assert ens["t_bed"].attrs["comment"] == "NaN where the full model did not run"
    assert ens["n_switch"].attrs["comment"] == "-1 where the full model did not run"
    sobol = io.read_netcdf(files["ease"]["sobol"])
    assert sobol["S2"].attrs["comment"] == "upper triangle: NaN on and below the diagonal"
    assert sobol["S1_conf"].attrs["long_name"] == "95 % half-width of S1"
    assert "output_mean" in sobol and "(scale:" not in sobol["output_mean"].attrs["long_name"]


def test_a_loguniform_parameter_is_still_drawn_on_a_log_axis(files):
    from granular import plotting

    fig = plotting.worst_ratio(io.read_netcdf(files["steepen"]["separation"]))
    scales = {ax.get_xlabel(): ax.get_xscale() for ax in fig.axes if ax.get_xlabel()}
    assert [s for label, s in scales.items() if label.startswith("$S$")] == ["log"], scales


# --------------------------------------------------------------------------- opening with labels


def test_plain_xarray_sees_the_cf_layout_and_the_backend_the_labels(files):
    path = files["steepen"]["sobol"]
    with xr.open_dataset(path) as plain:  # no engine: netCDF4, the CF layout as stored
        assert plain["ST"].dims == ("output_index", "parameter_index")
    with xr.open_dataset(path, engine="granular") as ds:
        assert ds["ST"].dims == ("output", "parameter")
        assert ds["ST"].mean("parameter").dims == ("output",)
        assert float(ds["ST"].sel(output="t_flow", parameter="S")) >= 0.0
        ref = io.read_netcdf(path)
        for name in ref.variables:  # the values of io.read_netcdf, bit for bit
            a, b = ds[name].values, ref[name].values
            assert a.dtype == b.dtype and np.array_equal(a, b, equal_nan=a.dtype.kind == "f"), name
        assert ds["scene"].item() == "steepen"


def test_a_plot_is_labelled_with_the_parameter_names(files):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    with xr.open_dataset(files["steepen"]["sobol"], engine="granular") as ds:
        fig = plt.figure()
        ds["ST"].sel(output="t_flow").plot()
        fig.canvas.draw()
        ax = fig.axes[0]
        assert [t.get_text() for t in ax.get_xticklabels()] == list(ds["parameter"].values)
        assert ax.get_xlabel() == "uncertain parameter"
        plt.close(fig)


def test_a_deposition_file_at_one_wave_speed_selects_like_an_erosion_file(files):
    path = files["ease"]["sobol"]
    with xr.open_dataset(path) as plain:
        assert plain.sizes["wave_speed_index"] == 1
    with xr.open_dataset(path, engine="granular") as ds:
        assert "wave_speed" not in ds.dims and ds["wave_speed"].item() == "isothermal"
        one = float(ds["ST"].sel(parameter="S", output="t_d"))
    with xr.open_dataset(path, engine="granular", squeeze_wave_speed=False) as kept:
        assert kept["ST"].dims == ("wave_speed", "output", "parameter")
        assert float(kept["ST"].sel(parameter="S", output="t_d", wave_speed="isothermal")) == one


def _scenes(files, **kw):
    paths = [files[s]["sobol"] for s in SCENES]
    return paths, xr.concat(
        [xr.open_dataset(p, engine="granular", squeeze_wave_speed=False) for p in paths],
        dim="scene",
        join="outer",
        combine_attrs="drop_conflicts",
        **kw,
    )


def test_scenes_combine_along_a_labelled_scene_dimension(files):
    paths, ds = _scenes(files)
    assert list(ds["scene"].values) == list(SCENES)
    assert {"t_e", "t_d", "t_flow"} <= set(ds["output"].values)  # each scene's outputs, NaN at the others'
    for scene, path in zip(SCENES, paths, strict=True):
        own = io.read_netcdf(path)["ST"]
        got = ds["ST"].sel(scene=scene, output=own["output"], parameter=own["parameter"])
        if "wave_speed" in own.dims:
            own = own.transpose(*got.dims)
        else:  # an erosion scene does not depend on the wave speed: its indices at every one
            got = got.isel(wave_speed=0)
        assert np.array_equal(got.values, own.values, equal_nan=True), scene
    assert "scene_name" not in ds.attrs and ds.attrs["study"] == io.read_netcdf(paths[0]).attrs["study"]


def test_open_mfdataset_over_scenes_gives_the_same(files):
    pytest.importorskip("dask")
    paths, joined = _scenes(files)
    with xr.open_mfdataset(
        paths,
        engine="granular",
        combine="nested",
        concat_dim="scene",
        join="outer",
        combine_attrs="drop_conflicts",
        squeeze_wave_speed=False,
    ) as ds:
        assert ds["ST"].compute().identical(joined["ST"])


def test_every_file_says_how_to_open_it_and_the_plain_recipe_works(files):
    import netCDF4

    for path in _every_file(files):
        with netCDF4.Dataset(path) as nc:  # what ncdump -h shows
            text = nc.getncattr("how_to_open")
            labels = [d[: -len("_index")] for d in nc.dimensions if d.endswith("_index")]
        assert 'engine="granular"' in text, path
        plain = re.search(r"xarray\.open_dataset\(path\)(\.swap_dims\([^)]*\))?", text).group(0)
        with eval(plain, {"xarray": xr, "path": str(path)}) as ds:
            assert not [d for d in ds.dims if d.endswith("_index")], (path, text)
            assert all(name in ds.indexes for name in labels), (path, labels)


# --------------------------------------------------------------------------- default plots


def _clipped_labels(da, skip=()) -> list[str]:
    """The axis labels (colorbar's too) of ``da.plot()`` on matplotlib's default figure (6.4 x 4.8 in at
    100 dpi) that reach outside it, as the Agg renderer draws them."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    with plt.style.context("default"):
        fig = plt.figure()
        da.plot()
        fig.canvas.draw()
        renderer, box = fig.canvas.get_renderer(), fig.bbox
        out = []
        for ax in fig.axes:
            for axis in ("x", "y"):
                label = getattr(ax, f"{axis}axis").label
                if not label.get_text() or (ax is fig.axes[0] and axis in skip):
                    continue
                e = label.get_window_extent(renderer)
                if e.x0 < box.x0 or e.y0 < box.y0 or e.x1 > box.x1 or e.y1 > box.y1:
                    out.append(
                        f"{da.name} {axis}label {label.get_text()!r} at x {e.x0:.0f}..{e.x1:.0f}, y {e.y0:.0f}..{e.y1:.0f}"
                    )
        plt.close(fig)
    return out


#: The main variables and the panel a reader draws of each: one output, one wave speed. A y axis of
#: strings (parameter names) leaves no room for any label beside them: its ylabel is not the attributes'
#: to fix; nor are the ratios' own (t_e / t_flow, one line), where tick labels of small values ("0.0005")
#: take the margin in some scenes.
MAIN = {
    "ensemble": {"t_flow": {}, "tau_lin": {}},
    "sobol": {"S1": {}, "ST": {}, "S1_conf": {}, "ST_conf": {}, "S2": {"skip": "y"}},
    "separation": {"max_ratio_in_bin": {"skip": "y"}},
}


def test_default_plots_of_the_main_variables_keep_their_labels_inside_the_figure(files):
    clipped = []
    for scene, kinds in files.items():
        for kind, variables in MAIN.items():
            ds = io.read_netcdf(kinds[kind])
            for name, how in ((n, h) for n, h in variables.items() if n in ds):  # an arrest has no tau_lin
                da = ds[name]
                for dim in ("wave_speed", "output"):
                    if dim in da.dims:
                        da = da.isel({dim: 0})
                clipped += [f"{scene}/{kind}: {c}" for c in _clipped_labels(da, **how)]
    assert not clipped, "\n".join(clipped)
