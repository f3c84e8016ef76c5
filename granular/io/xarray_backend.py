"""The xarray backend of granular's files: ``xarray.open_dataset(path, engine="granular")``.

On disk a file keeps CF's layout (:mod:`granular.io`): the labels of a dimension are an auxiliary
coordinate, ``parameter(parameter_index)``, because a string variable may not share its dimension's
name. Plain ``xarray.open_dataset`` therefore gives the dimension ``parameter_index``: ``ds.ST.mean("parameter")``
fails and a plot labels its axis with integers. This backend opens the file as :func:`granular.io.open_netcdf`
does, with the labels as indexed dimensions (``ds.ST.sel(parameter="S")``, ``ds.ST.mean("parameter")``), and:

* a ``wave_speed`` dimension of length 1 (a deposition scene analysed at one wave speed) becomes a
  scalar coordinate, so a deposition file selects like an erosion file:
  ``float(ds.ST.sel(parameter="phi1", output="t_d"))``. ``squeeze_wave_speed=False`` keeps the dimension.
* a study file's ``scene_name`` attribute becomes a scalar coordinate ``scene``, so files of several
  scenes combine along a labelled dimension ``scene``::

      xr.concat([xr.open_dataset(p, engine="granular") for p in paths], dim="scene",
                join="outer", combine_attrs="drop_conflicts")
      xr.open_mfdataset(paths, engine="granular", combine="nested", concat_dim="scene",
                        join="outer", combine_attrs="drop_conflicts")  # needs dask

  ``join="outer"``: the scenes' outputs differ (``t_e`` where the bed erodes, ``t_d`` where it is
  deposited), each scene's values are NaN at the others' labels. ``combine_attrs="drop_conflicts"``
  keeps the global attributes the scenes share.

The package registers the backend as the entry point ``granular`` of ``xarray.backends``
(pyproject.toml). It never claims a file on its own (:meth:`GranularBackend.guess_can_open` is
False): without ``engine="granular"`` xarray opens a file with netCDF4 as before.
"""

from __future__ import annotations

from xarray.backends import BackendEntrypoint

#: The labelled dimension that becomes a scalar coordinate when it has one value.
SQUEEZED = "wave_speed"


class GranularBackend(BackendEntrypoint):
    """``engine="granular"``: a granular netCDF file with its labels as indexed dimensions."""

    description = "granular's CF netCDF files, with their labels (parameter, output, ...) as indexed dimensions"
    open_dataset_parameters = (
        "filename_or_obj",
        "drop_variables",
        "mask_and_scale",
        "decode_times",
        "concat_characters",
        "decode_coords",
        "use_cftime",
        "decode_timedelta",
        "squeeze_wave_speed",
    )

    def open_dataset(self, filename_or_obj, *, drop_variables=None, squeeze_wave_speed: bool = True, **kwargs):
        """The file as the netCDF4 backend opens it (``kwargs``: its decoding options), with
        :func:`granular.io.with_labels`, a size-1 ``wave_speed`` squeezed and ``scene`` from ``scene_name``."""
        from xarray.backends.netCDF4_ import NetCDF4BackendEntrypoint

        from .. import io

        io.set_chunk_cache()
        store = NetCDF4BackendEntrypoint().open_dataset(filename_or_obj, drop_variables=drop_variables, **kwargs)
        ds = io.with_labels(store)
        if squeeze_wave_speed and ds.sizes.get(SQUEEZED) == 1:
            ds = ds.squeeze(SQUEEZED)
        if isinstance(ds.attrs.get("scene_name"), str) and "scene" not in ds.variables:
            ds = ds.assign_coords(scene=((), ds.attrs["scene_name"], {"long_name": "scene of the study"}))
        ds.set_close(store.close)
        return ds

    def guess_can_open(self, filename_or_obj) -> bool:
        return False
