"""
3. Reading the files
====================

``snakemake -c2`` (and :func:`granular.run_study` with a directory) writes four netCDF files per
scene, ``samples.nc``, ``ensemble.nc``, ``sobol.nc`` and ``separation.nc``, and ``verdict.txt``
(the layout and every variable: :doc:`/reference/files`). Here a small study writes them into a
temporary directory, and we read them back.
"""

import tempfile
from pathlib import Path

import granular
from granular import io

out = Path(tempfile.mkdtemp(prefix="granular-files-")) / "quick"
quick = {"study": "quick", "N": 64, "scenes": {"ease": None, "steepen": None}}
granular.run_study(quick, out, log=lambda line: None)
print(sorted(str(p.relative_to(out)) for p in out.rglob("*") if p.is_file()))

# %%
# :func:`granular.io.read_netcdf` opens a file into memory with its labels (``output``,
# ``parameter``) as indexed dimensions, so selecting by name works:

sobol = io.read_netcdf(out / "erosion" / "sobol.nc")
print(sobol.ST.sel(output="t_e_over_t_flow").to_series())

# %%
# Every variable says what it is and what it is measured in: model quantities are nondimensional
# (``units: "1"``) with their scale in a ``scale`` attribute, times in (d/g)^½.

ensemble = io.read_netcdf(out / "erosion" / "ensemble.nc")
print({k: ensemble.t_flow.attrs[k] for k in ("long_name", "units", "scale")})

# %%
# Every file carries its provenance: the resolved study as YAML, the seed, the package versions.

print(io.config_from_attrs(ensemble)["N"], ensemble.attrs["seed"])
print(ensemble.attrs["package_versions"])

# %%
# The files are plain netCDF-4 (CF-1.10): ``xarray.open_dataset`` opens them too (then
# :func:`granular.io.index_labels` to select by label), and so do ``netCDF4.Dataset``, ``ncdump``
# and any other language's netCDF library (:doc:`/howto/read_results`).

import netCDF4  # noqa: E402

with netCDF4.Dataset(out / "erosion" / "separation.nc") as nc:
    print(sorted(nc.variables)[:8], "...")
