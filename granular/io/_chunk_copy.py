"""The chunk-copy join of :func:`granular.io.concat_netcdf`: files' compressed chunks copied as they are
(HDF5 direct chunk I/O through h5py) into one file whose structure netCDF4 mirrors from the first.

The join is what lets a sharded study scale: no job decompresses, compresses or holds the whole.
"""

from __future__ import annotations

import contextlib

import numpy as np


@contextlib.contextmanager
def _h5(path, mode="r"):
    import h5py

    with h5py.File(path, mode) as f:
        yield f


def chunk_plan(paths: list[str], dim: str) -> dict | None:
    """``{"length": total, "offsets": [...], "chunked": {name: axis}}`` when the files hold the same
    variables along ``dim``, chunked alike, and each file but the last fills whole chunks; else None."""
    import netCDF4

    lengths, layout = [], None
    for i, path in enumerate(paths):
        with netCDF4.Dataset(path) as f:
            if dim not in f.dimensions:
                return None
            lengths.append(len(f.dimensions[dim]))
            # the filters too: a chunk copied into a variable that filters differently would not read back
            along = {
                n: (v.dimensions.index(dim), v.chunking(), v.filters())
                for n, v in f.variables.items()
                if dim in v.dimensions
            }
        if layout is None:
            layout = along
        if along != layout or any(c == "contiguous" for _, c, _ in along.values()):
            return None
        if i < len(paths) - 1 and any(lengths[-1] % c[axis] for axis, c, _ in along.values()):
            return None
    offsets = [0, *np.cumsum(lengths)[:-1].tolist()]
    return {"length": int(sum(lengths)), "offsets": offsets, "chunked": {n: a for n, (a, _, _) in layout.items()}}


def mirror_structure(src, out, dim: str, plan: dict) -> None:
    """The variables of ``src`` (netCDF4.Dataset) in ``out``: same types, filters, chunk shapes, fill
    values and attributes, ``dim`` of the plan's length; values only of the variables without ``dim``."""
    for name, d in src.dimensions.items():
        out.createDimension(name, plan["length"] if name == dim else len(d))
    # xarray writes a concatenation's data variables first, then its dimension coordinates, then the
    # labels (auxiliary coordinates x(x_index), which the data variables name in their ``coordinates``)
    labels = {
        c for v in src.variables.values() if "coordinates" in v.ncattrs() for c in v.getncattr("coordinates").split()
    }
    names = sorted(src.variables, key=lambda n: (n in src.dimensions or n in labels, n not in src.dimensions))
    for name, var in ((n, src.variables[n]) for n in names):
        filters = var.filters() or {}
        chunking = var.chunking()
        attrs = {k: var.getncattr(k) for k in var.ncattrs() if k != "_FillValue"}
        new = out.createVariable(
            name,
            var.datatype,
            var.dimensions,
            zlib=bool(filters.get("zlib")),
            complevel=filters.get("complevel", 4) or 4,
            shuffle=bool(filters.get("shuffle")),
            contiguous=chunking == "contiguous",
            chunksizes=None if chunking == "contiguous" else chunking,
            fill_value=var.getncattr("_FillValue") if "_FillValue" in var.ncattrs() else None,
        )
        new.setncatts(attrs)
        if name not in plan["chunked"]:
            var.set_auto_maskandscale(False)
            new.set_auto_maskandscale(False)
            new[...] = var[...]


def copy_chunks(paths: list[str], out_path: str, plan: dict) -> None:
    """Every chunk of every file's variables along the dim, at its offset in the output."""
    with _h5(out_path, "r+") as out:
        for path, offset in zip(paths, plan["offsets"], strict=True):
            with _h5(path) as f:
                for name, axis in plan["chunked"].items():
                    src, dst = f[name].id, out[name].id
                    for j in range(src.get_num_chunks()):
                        at = list(src.get_chunk_info(j).chunk_offset)
                        mask, data = src.read_direct_chunk(tuple(at))
                        at[axis] += offset
                        dst.write_direct_chunk(tuple(at), data, filter_mask=mask)
