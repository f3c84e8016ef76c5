"""The input and output of granular: self-describing netCDF with provenance, written atomically.

The model core knows nothing of files; everything that reaches the disk goes through this package (the
chunk-copy join of sharded files is its private ``_chunk_copy``; ``xarray_backend`` is ``engine="granular"``).

* :func:`write_netcdf` writes an ``xarray.Dataset`` with zlib compression on the numeric variables
  where it pays (``_compresses``), checks that every data variable carries ``units`` and ``long_name``, adds provenance
  global attributes and writes atomically: first to a temporary file in the target directory,
  then ``os.replace`` onto the final name, so a failed or killed job never leaves a file that
  looks finished.
* :func:`read_netcdf` opens a file fully into memory and closes it (safe to overwrite afterwards).
* Labels (a string dimension coordinate such as ``parameter``) are written as CF auxiliary coordinates,
  ``parameter(parameter_index)`` in fixed-length chars (:func:`labels_to_cf`); the readers make them
  indexed dimensions again (:func:`index_labels`), so ``ds.sel(parameter="S")`` works.
* :func:`write_text`, :func:`write_json` and :func:`write_figure` write text, JSON and matplotlib
  figures the same atomic way.
* :func:`rule_log` is the one way a workflow script logs: a context manager that opens the rule's
  log file and yields a ``log(line)`` function writing each line to the log and to stderr.
* :func:`provenance` builds the provenance attributes (creation time, package versions, and
  whatever the caller adds: resolved config, seed, sampler, ...).

Files open with ``xarray.open_dataset(path, engine="granular")`` (``granular.io.xarray_backend``: the
labels as indexed dimensions), with plain ``xarray.open_dataset`` (then :func:`index_labels`, or the
``swap_dims`` call the file's ``how_to_open`` attribute gives) and with plain ``netCDF4.Dataset``. Booleans are stored
as int8 (xarray restores them), nested attributes (dicts, lists of strings) as YAML text.
"""

from __future__ import annotations

import contextlib
import datetime as _dt
import json
import os
import shutil
import sys
import tempfile
import traceback
import zlib
from collections.abc import Callable, Iterator, Mapping, Sequence
from importlib import metadata
from pathlib import Path

import numpy as np
import xarray as xr
import yaml

from .. import units
from ..plain_data import plain_data
from . import _chunk_copy

#: Packages whose versions go into every file's ``package_versions`` attribute.
VERSIONED_PACKAGES = ("granular", "numpy", "scipy", "numba", "SALib", "xarray", "netCDF4", "matplotlib", "snakemake")

#: zlib level: level 1 writes much faster than higher levels for files a little larger, and reading
#: costs the same (docs/performance.md, "Choices measured").
COMPRESSION_LEVEL = 1

#: Whether a variable of this dtype kind goes through HDF5's byte shuffle before zlib. Integers and flags:
#: yes. Floats: no. Their repeats are whole 8-byte values (the rows of a Sobol' block share most outputs;
#: the design's values have few significant bits), and shuffling the bytes apart hides them.
SHUFFLE = {"f": False, "i": True, "u": True, "b": True}

#: A float variable is compressed when zlib stores its first :data:`PROBE_VALUES` values in at most this
#: fraction of their bytes; otherwise it is written raw: zlib's cost grows as its gain shrinks. The probe
#: predicts the whole, since the repeats it finds are those within a Sobol' block of rows.
MAX_COMPRESSED_FRACTION = 0.5
PROBE_VALUES = 2**14

CONVENTIONS = "CF-1.10"


def package_versions(packages=VERSIONED_PACKAGES) -> str:
    """``"name version, name version, ..."`` of the installed packages (``absent`` if not installed)."""
    return ", ".join(f"{name} {_version(name)}" for name in packages)


def provenance(config: Mapping | None = None, **attrs) -> dict:
    """Provenance global attributes: ``created`` (UTC, ISO 8601), ``package_versions``, the resolved
    ``config`` as YAML text (when given) and any further ``attrs`` (seed, sampler, N, ...)."""
    out = {
        "created": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"),
        "package_versions": package_versions(),
    }
    if config is not None:
        out["config"] = yaml.safe_dump(plain_data(config), sort_keys=False)
    out.update(attrs)
    return out


def write_netcdf(ds: xr.Dataset, path, provenance: Mapping | None = None, *, compress: bool = True) -> Path:
    """Write ``ds`` to ``path`` atomically, compressed, with ``provenance`` merged into its global attributes.

    Parameters
    ----------
    ds : xarray.Dataset
        Every data variable must have ``units`` and ``long_name`` attributes (``units = "1"`` for
        dimensionless numbers, flags and counts); a missing one raises ValueError naming the variable.
    path : str or Path
        Target file; its directory is created if needed.
    provenance : mapping, optional
        Extra global attributes (see :func:`provenance`); values that netCDF cannot store
        natively (dicts, None, booleans, lists of strings) are converted to text.
    compress : bool
        Zlib compression (level ``COMPRESSION_LEVEL``, byte shuffle by :data:`SHUFFLE`) on the numeric
        variables where it pays (``_compresses``: integers and flags, floats it at least halves).

    Returns
    -------
    Path
        The written file. Nothing exists at ``path`` until the file is complete.
    """
    path = Path(path)
    missing = [
        f"{name} lacks {key!r}"
        for name, var in ds.data_vars.items()
        for key in ("units", "long_name")
        if key not in var.attrs
    ]
    if missing:
        raise ValueError(
            f"write_netcdf({path.name}): every data variable needs units and long_name: {'; '.join(missing)}"
        )
    out = units.name_scales(labels_to_cf(ds).copy())  # a copy: the caller's attributes stay as they are
    out.attrs = _global_attrs(ds.attrs, provenance, path, _label_names(out))
    for name in list(out.variables):
        out[name].attrs = _netcdf_attrs(out[name].attrs)
    encoding = {}
    for name, var in out.variables.items():
        enc = {}
        if _is_string(var):
            enc["dtype"] = "S1"  # fixed-length chars (dimension string{length}): CF tools refuse vlen strings
        if compress and var.dtype.kind in "fiub" and var.ndim > 0:
            if _compresses(var.values):
                enc.update(zlib=True, complevel=COMPRESSION_LEVEL, shuffle=SHUFFLE[var.dtype.kind])
            else:
                # chunked all the same, so concat_netcdf can copy a shard's chunks as they are
                enc["chunksizes"] = (*(1 for _ in var.shape[:-1]), max(var.shape[-1], 1))
        if var.dtype.kind == "f" and name in out.data_vars:
            enc["_FillValue"] = np.nan
        elif name in out.coords:
            enc["_FillValue"] = None  # CF: coordinate variables hold no missing values
        if enc:
            encoding[name] = enc
    return _atomic(path, lambda tmp: out.to_netcdf(tmp, engine="netcdf4", format="NETCDF4", encoding=encoding))


def _compresses(values: np.ndarray) -> bool:
    """Whether zlib pays on ``values``: always for integers and flags (shuffled, they shrink 100x),
    for floats when it stores a probe of them in at most :data:`MAX_COMPRESSED_FRACTION` of its bytes."""
    if values.dtype.kind != "f":
        return True
    probe = np.ascontiguousarray(values.flat[:PROBE_VALUES]).tobytes()
    return len(zlib.compress(probe, COMPRESSION_LEVEL)) <= MAX_COMPRESSED_FRACTION * len(probe)


def _global_attrs(attrs: Mapping, provenance: Mapping | None, path: Path, labels: Sequence[str]) -> dict:
    """A file's global attributes as :func:`write_netcdf` writes them: CF's, its own, provenance, and
    how to open it (:func:`how_to_open`, of the file's ``labels``)."""
    out = {**_netcdf_attrs(attrs), **_netcdf_attrs(dict(provenance or {}))}
    return {**cf_global_attrs(out, path), **out, "how_to_open": how_to_open(labels)}


def how_to_open(labels: Sequence[str]) -> str:
    """The ``how_to_open`` global attribute: the call that gives a file's ``labels`` (``parameter``,
    ``output``, ...) as indexed dimensions, with granular installed and with plain xarray."""
    if not labels:
        return 'xarray.open_dataset(path), or with granular installed xarray.open_dataset(path, engine="granular")'
    swaps = ", ".join(f'{name}{INDEX_SUFFIX}="{name}"' for name in labels)
    return (
        'with granular installed: xarray.open_dataset(path, engine="granular"); with plain xarray:'
        f" xarray.open_dataset(path).swap_dims({swaps}). Either gives {', '.join(labels)} as indexed"
        f' dimensions: ds.sel({labels[0]}=...) and ds.mean("{labels[0]}") then work'
    )


#: On disk, a dimension labelled by strings (``parameter``, ``output``, ``reason``, ...) is ``parameter_index``
#: and the labels ``parameter(parameter_index)`` an auxiliary coordinate of fixed-length chars
#: (dimension ``string{length}``): CF (§1.3) keeps ``x(x)`` for numeric, monotonic coordinates, §6.1 puts labels
#: in an auxiliary coordinate, and CF tools reject or crash on a string ``x(x)`` or a vlen string.
INDEX_SUFFIX = "_index"


def _is_string(var) -> bool:
    return var.dtype.kind in "OUS"


def _is_label(name, var) -> bool:
    """Whether ``var`` is the labels of a dimension as the file stores them (``name(name_index)``)."""
    return var.dims == (f"{name}{INDEX_SUFFIX}",) and _is_string(var)


def _label_names(ds: xr.Dataset) -> list[str]:
    """The labels of a dataset in the file's layout (``x(x_index)``, strings), by name."""
    return [name for name, var in ds.variables.items() if _is_label(name, var)]


def _file_label_names(f) -> list[str]:
    """:func:`_label_names` of a file open as a ``netCDF4.Dataset`` (labels as fixed-length chars)."""
    return [n for n, v in f.variables.items() if v.dimensions[:1] == (f"{n}{INDEX_SUFFIX}",) and v.dtype.kind == "S"]


def labels_to_cf(ds: xr.Dataset) -> xr.Dataset:
    """A copy of ``ds`` with every string dimension coordinate ``x(x)`` as labels ``x(x_index)`` (the file's layout)."""
    labels = [name for name, var in ds.coords.items() if var.dims == (name,) and _is_string(var)]
    taken = [f"{name}{INDEX_SUFFIX}" for name in labels if f"{name}{INDEX_SUFFIX}" in {*ds.dims, *ds.variables}]
    if taken:
        raise ValueError(f"labels_to_cf: {', '.join(taken)} already in the dataset; the labels need these names")
    if not labels:
        return ds.copy()
    return ds.drop_indexes(labels).rename_dims({name: f"{name}{INDEX_SUFFIX}" for name in labels})


def index_labels(ds: xr.Dataset) -> xr.Dataset:
    """A file's labels as indexed dimension coordinates again: ``parameter(parameter_index)`` becomes
    ``parameter(parameter)``, so ``ds.sel(parameter="S")`` works. :func:`read_netcdf` and :func:`open_netcdf`
    do this; call it on a file opened with ``xarray.open_dataset`` (or ``ds.set_xindex("parameter")``
    for one label). Strings come back as numpy strings, as they were written (chars decode as objects)."""
    chars = [n for n, v in ds.variables.items() if v.dtype.kind == "O" and "char_dim_name" in v.encoding]
    strings = {name: ds[name].astype(str) for name in chars}
    ds = ds.assign_coords({n: v for n, v in strings.items() if n in ds.coords})
    ds = ds.assign({n: v for n, v in strings.items() if n not in ds.coords})
    swaps = {var.dims[0]: name for name, var in ds.coords.items() if _is_label(name, var)}
    return ds.swap_dims(swaps) if swaps else ds


def _atomic(path, write: Callable[[str], object], suffix: str = ".tmp") -> Path:
    """Call ``write(tmp)`` on a temporary file beside ``path``, then move it onto ``path``."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=suffix, dir=path.parent)
    os.close(fd)
    try:
        write(tmp)
        # mkstemp creates the file 0600 and os.replace keeps that: give results the usual mode
        os.chmod(tmp, 0o644)
        os.replace(tmp, path)
    except (OSError, RuntimeError) as err:  # netCDF4 and HDF5 report a full disk as RuntimeError('NetCDF: ...')
        Path(tmp).unlink(missing_ok=True)
        if isinstance(err, OSError) or str(err).startswith(("NetCDF", "HDF")):
            raise WriteError(path, err) from err
        raise
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


class WriteError(OSError):
    """Writing a result failed (a full disk, a lost mount): says where and why, and that nothing was
    left at the target (the partial temporary file is removed; an older file there is untouched)."""

    def __init__(self, path: Path, cause: BaseException):
        try:
            free = f"; {shutil.disk_usage(path.parent).free / 1e6:.0f} MB free there"
        except OSError:
            free = ""
        code = getattr(cause, "errno", None)
        reason = os.strerror(code) if code else str(cause) or type(cause).__name__
        text = (
            f"could not write {path}: {reason}{free}. Nothing was written at that path (the partial"
            " temporary file was removed); free space or choose another results directory, then rerun"
        )
        super().__init__(*((code, text) if code else (text,)))
        self.path = path


def write_text(text: str, path) -> Path:
    """Write ``text`` (UTF-8) to ``path`` atomically."""
    return _atomic(path, lambda tmp: Path(tmp).write_text(text, encoding="utf-8"))


def write_json(obj, path, *, default: Callable | None = None) -> Path:
    """Write ``obj`` as indented JSON to ``path`` atomically (``default`` as in :func:`json.dumps`)."""
    return write_text(json.dumps(obj, indent=2, default=default) + "\n", path)


def write_figure(fig, path, *, dpi: int = 130, close: bool = True) -> Path:
    """Save a matplotlib figure to ``path`` atomically (format from the suffix); close it afterwards."""
    path = Path(path)
    fmt = path.suffix.lstrip(".") or "png"
    try:
        return _atomic(path, lambda tmp: fig.savefig(tmp, dpi=dpi, format=fmt), suffix=f".tmp{path.suffix}")
    finally:
        # only pyplot's figures need closing, and a job that drew none should not import pyplot
        if close and getattr(fig.canvas, "manager", None) is not None:
            import matplotlib.pyplot as plt

            plt.close(fig)


@contextlib.contextmanager
def rule_log(snakemake, *, echo: bool = True) -> Iterator[Callable[[str], None]]:
    """The log of a workflow script: opens ``snakemake.log[0]`` and yields ``log(line)``.

    Each line goes to the log file and (``echo``) to stderr, flushed, so progress shows while a
    job runs; whatever the script or a library prints to stdout or stderr lands in the log too, and
    so does the traceback of an error the script raises (then re-raised).

    Parameters
    ----------
    snakemake : snakemake.script.Snakemake
        The object Snakemake hands the script; its ``log[0]`` is the log file.
    echo : bool
        Write each line to stderr too.

    Yields
    ------
    callable
        ``log(line)``, which writes one line.
    """
    with open(snakemake.log[0], "w") as f:
        err = sys.stderr

        def log(line: str) -> None:
            print(line, file=f, flush=True)
            if echo:
                print(line, file=err, flush=True)

        with contextlib.redirect_stdout(f), contextlib.redirect_stderr(f):
            try:
                yield log
            except BaseException:
                # the rule's log is where Snakemake points first; on a cluster the traceback would
                # otherwise be only in the scheduler's job log
                traceback.print_exc(file=f)
                raise


REFERENCES = (
    "J. T. Jenkins and D. Berzi, Erosion and deposition in depth-averaged models of dense, dry, inclined,"
    " granular flows, Phys. Rev. E 94, 052904 (2016), doi:10.1103/PhysRevE.94.052904"
)


def cf_global_attrs(attrs: Mapping, path: Path) -> dict:
    """The CF global attributes a file lacks: Conventions, title, history, source, references, and what
    the nondimensional units mean (``units_convention``)."""
    from ..units import SCALES_TEXT

    version = _version("granular")
    where = ", ".join(f"{k} {attrs[k]}" for k in ("study", "scene_name") if k in attrs)
    created = attrs.get("created") or _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds")
    return {
        "Conventions": CONVENTIONS,
        "title": f"granular {path.stem}" + (f" ({where})" if where else ""),
        "history": f"{created}: written by granular {version}",
        "source": f"granular {version}: the Jenkins & Berzi (2016) model of erosion and deposition under dense,"
        " dry, inclined granular flows",
        "references": REFERENCES,
        "units_convention": SCALES_TEXT,
    }


def _version(name: str) -> str:
    try:
        return metadata.version(name)
    except metadata.PackageNotFoundError:
        return "absent"


#: HDF5 chunk cache per variable of an open file. netCDF's default (64 MiB) keeps the decompressed
#: chunks of every variable while a file is open, a second copy of a large ensemble beside the data.
#: Every read here takes each chunk once, so a small cache costs nothing.
CHUNK_CACHE_BYTES = 2**20


def _open(path, **kwargs) -> xr.Dataset:
    set_chunk_cache()
    return xr.open_dataset(path, engine="netcdf4", **kwargs)


def set_chunk_cache() -> None:
    """:data:`CHUNK_CACHE_BYTES` for the files netCDF4 opens from now on, in this process."""
    import netCDF4

    netCDF4.set_chunk_cache(CHUNK_CACHE_BYTES)


def with_labels(ds: xr.Dataset) -> xr.Dataset:
    """:func:`index_labels` of a lazily opened file, closing the file when the result is closed."""
    out = index_labels(ds)
    if out is not ds:
        out.set_close(ds.close)  # the new dataset closes the file (at the end of a with block)
    return out


def read_netcdf(path, variables=None, rows: Mapping[str, slice] | None = None, *, index: bool = True) -> xr.Dataset:
    """Open a netCDF file written by :func:`write_netcdf` fully into memory (the file is closed on return).

    Parameters
    ----------
    path : str or Path
        The file.
    variables : sequence of str, optional
        Load only these data variables (and the coordinates), so a job that needs a few outputs of a
        large ensemble holds only those.
    rows : mapping of str to slice, optional
        Load only these rows of these dimensions (a shard of the design reads its own, decompressing
        only the chunks they lie in).
    index : bool
        False: the dimension coordinates without a pandas index (xarray copies a coordinate to build
        one: 7.3 M rows at 2^19 with S2), for a reader that takes their values and selects nothing by
        label.

    Returns
    -------
    xarray.Dataset
        The file's contents in memory, its labels (``output``, ``parameter``, ...) indexed dimensions
        again (:func:`index_labels`), so ``ds.sel(parameter="S")`` works.
    """
    with _open(path, create_default_indexes=index) as ds:
        if variables is not None:
            ds = ds[list(variables)]
        if rows:
            ds = ds.isel(rows)
        return index_labels(ds.load())


def open_netcdf(path, drop: Sequence[str] = ()) -> xr.Dataset:
    """Open a netCDF file lazily (values read on access); use as a context manager, ``with open_netcdf(p) as ds``.

    For a job that combines large files (the gather of shards) without holding each one twice.

    Parameters
    ----------
    path : str or Path
        The file.
    drop : sequence of str
        Variables not to open at all, e.g. the ``sample`` coordinate, which xarray would read in full
        at opening to index it.

    Returns
    -------
    xarray.Dataset
        The file, open; its labels indexed dimensions again (:func:`index_labels`). Closing it closes
        the file.
    """
    return with_labels(_open(path, cache=False, drop_variables=list(drop) or None))


def config_from_attrs(ds: xr.Dataset) -> dict:
    """The resolved config stored in a file's ``config`` attribute, as a dict."""
    if "config" not in ds.attrs:
        raise KeyError("this file has no 'config' provenance attribute")
    return yaml.safe_load(ds.attrs["config"])


def _netcdf_attrs(attrs: Mapping) -> dict:
    """Attributes netCDF can store: numbers, strings and 1-D numeric arrays; the rest as text."""
    out = {}
    for key, value in attrs.items():
        if isinstance(value, bool | np.bool_):
            out[key] = np.int8(value)
        elif value is None:
            out[key] = "none"
        elif isinstance(value, Mapping):
            out[key] = yaml.safe_dump(plain_data(value), sort_keys=False).strip()
        elif isinstance(value, list | tuple):
            if all(isinstance(v, int | float | np.number) and not isinstance(v, bool) for v in value) and value:
                out[key] = np.asarray(value)
            else:
                out[key] = ", ".join(str(v) for v in value)
        else:
            out[key] = value
    return out


def concat_netcdf(paths, out_path, attrs: Mapping, provenance: Mapping | None = None, *, dim: str = "sample"):
    """Files of :func:`write_netcdf` with the same variables, one after the other along ``dim``, into one
    file with global attributes ``attrs`` and ``provenance`` (as :func:`write_netcdf` merges them).

    Copies the files' compressed chunks as they are (HDF5 direct chunk I/O): the values are those of
    the files bit for bit, nothing is decompressed or compressed again and no variable is held in
    memory. Variables without ``dim`` (coordinates such as ``wave_speed``) come from the first file.
    Returns None, writing nothing, when the chunks cannot tile the output (a file's length along
    ``dim`` not a multiple of its chunk, except the last file's, or chunk shapes that differ): then
    the caller concatenates the values.
    """
    import netCDF4

    paths = [str(p) for p in paths]
    attrs = whole_attrs(attrs)
    plan = _chunk_copy.chunk_plan(paths, dim)
    if plan is None:
        return None
    out_path = Path(out_path)

    def write(tmp):
        with netCDF4.Dataset(paths[0]) as src, netCDF4.Dataset(tmp, "w", format="NETCDF4") as out:
            for key, value in _global_attrs(attrs, provenance, out_path, _file_label_names(src)).items():
                out.setncattr(key, value)
            _chunk_copy.mirror_structure(src, out, dim, plan)
        _chunk_copy.copy_chunks(paths, tmp, plan)

    return _atomic(out_path, write)


def whole_attrs(attrs: Mapping) -> dict:
    """A part's global attributes for the file that joins the parts: without the part's own title and
    history (they name the part; :func:`cf_global_attrs` gives the whole its own)."""
    return {k: v for k, v in attrs.items() if k not in ("title", "history")}
