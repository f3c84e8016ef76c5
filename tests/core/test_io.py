"""granular.io: netCDF round trip, provenance, compression, atomic writes."""

import h5py
import netCDF4
import numpy as np
import pytest
import xarray as xr

from granular import io


def _dataset():
    rng = np.random.default_rng(1)
    ds = xr.Dataset(
        {
            "t_e": ("sample", rng.random(50), {"long_name": "erosion time scale", "units": "(d/g)^(1/2)"}),
            "valid": ("sample", rng.random(50) > 0.2, {"long_name": "sample inside the model", "units": "1"}),
            "count": (("sample", "k"), rng.integers(0, 9, (50, 3)), {"long_name": "counts", "units": "1"}),
            "S1": (("output",), [0.1, 0.2], {"long_name": "first-order index", "units": "1"}),
        },
        coords={"sample": np.arange(50), "output": ["t_e", "t_flow"]},
        attrs={"regime": "erosion", "flag": True, "nested": {"a": 1, "b": [1, 2]}},
    )
    return ds


def test_round_trip_xarray_and_netcdf4(tmp_path):
    ds = _dataset()
    path = io.write_netcdf(ds, tmp_path / "sub" / "x.nc", provenance=io.provenance({"N": 8, "seed": 3}, seed=3, N=8))
    back = io.read_netcdf(path)
    for name in ds.data_vars:
        np.testing.assert_array_equal(back[name].values, ds[name].values)
        assert back[name].attrs["units"] == ds[name].attrs["units"]
        assert back[name].attrs["long_name"] == ds[name].attrs["long_name"]
    assert back["valid"].dtype == bool
    assert list(back["output"].values) == ["t_e", "t_flow"]
    assert back.attrs["seed"] == 3 and back.attrs["N"] == 8
    assert io.config_from_attrs(back) == {"N": 8, "seed": 3}
    assert "numpy" in back.attrs["package_versions"] and "created" in back.attrs
    with netCDF4.Dataset(path) as nc:
        assert nc.variables["t_e"].filters()["zlib"] is False  # random doubles: zlib would not halve them
        assert nc.variables["valid"].filters()["zlib"] is True  # flags always compress
        assert nc.variables["t_e"].units == "(d/g)^(1/2)"
        np.testing.assert_array_equal(nc.variables["t_e"][:], ds["t_e"].values)
        assert nc.getncattr("Conventions").startswith("CF")


def test_floats_are_compressed_where_zlib_at_least_halves_them(tmp_path):
    """A design-like column (each value repeated within its block of rows) is stored compressed, random
    doubles raw but chunked (so a concatenation can copy their chunks); integers always compressed."""
    rng = np.random.default_rng(2)
    n = 3 * io.PROBE_VALUES
    repeated = np.repeat(rng.random(n // 8), 8)
    noise = rng.random(n)
    ds = xr.Dataset(
        {
            "repeated": ("sample", repeated, {"long_name": "a column of blocks", "units": "1"}),
            "noise": ("sample", noise, {"long_name": "random doubles", "units": "1"}),
            "block": ("sample", np.arange(n) // 8, {"long_name": "block", "units": "1"}),
        }
    )
    path = io.write_netcdf(ds, tmp_path / "x.nc")
    with netCDF4.Dataset(path) as nc:
        assert nc["repeated"].filters()["zlib"] and nc["block"].filters()["zlib"] and nc["block"].filters()["shuffle"]
        assert not nc["noise"].filters()["zlib"] and nc["noise"].chunking() == [n]
        stored = {name: nc[name] for name in ("repeated", "noise")}
        for name, values in (("repeated", repeated), ("noise", noise)):
            assert np.array_equal(stored[name][:], values)
    with h5py.File(path) as f:  # raw: the doubles' n x 8 bytes; compressed: well under half of them
        assert f["noise"].id.get_storage_size() == 8 * n
        assert f["repeated"].id.get_storage_size() < 0.5 * 8 * n
    assert io.write_netcdf(ds, tmp_path / "y.nc", compress=False)
    with netCDF4.Dataset(tmp_path / "y.nc") as nc:
        assert not any(nc[name].filters()["zlib"] for name in ("repeated", "noise", "block"))


def test_concat_declines_parts_that_filter_a_variable_differently(tmp_path):
    """A part whose variable is raw where another's is compressed: copying its chunks would not read
    back, so the concatenation is left to the caller."""
    rng = np.random.default_rng(3)
    n = io.PROBE_VALUES
    columns = [np.repeat(rng.random(n // 8), 8), rng.random(n)]  # compresses, does not
    paths = [
        io.write_netcdf(
            xr.Dataset(
                {"x": ("sample", x, {"long_name": "x", "units": "1"})}, coords={"sample": np.arange(i * n, (i + 1) * n)}
            ),
            tmp_path / f"{i}.nc",
        )
        for i, x in enumerate(columns)
    ]
    assert io.concat_netcdf(paths, tmp_path / "all.nc", {}) is None
    assert not (tmp_path / "all.nc").exists()


def test_labels_are_auxiliary_char_coordinates_on_disk_and_indexes_when_read(tmp_path):
    """CF 6.1: a string dimension coordinate is written as labels output(output_index) in chars, named by the
    data variables' coordinates attribute; read_netcdf and index_labels make it a selectable index again."""
    ds = _dataset().assign_coords(parameter=("parameter", ["c_hat", "S", "phi1"], {"long_name": "input"}))
    ds["ST"] = (("output", "parameter"), [[0.1, 0.2, 0.3], [0.4, 0.5, 0.6]], {"long_name": "total", "units": "1"})
    ds["largest"] = ("output", ["S", "phi1"], {"long_name": "input with the largest ST", "units": "1"})
    path = io.write_netcdf(ds, tmp_path / "x.nc")
    with netCDF4.Dataset(path) as nc:
        assert "output" not in nc.dimensions and nc.dimensions["output_index"].size == 2
        assert nc["parameter"].dimensions == ("parameter_index", "string5") and nc["parameter"].dtype == "S1"
        assert set(nc["ST"].coordinates.split()) == {"output", "parameter"}
        assert not [v for v in nc.variables.values() if v.dtype is str]  # no variable-length strings
    for back in (io.read_netcdf(path), io.index_labels(xr.open_dataset(path))):
        assert back["ST"].dims == ("output", "parameter") and set(back.indexes) == {"sample", "output", "parameter"}
        assert float(back["ST"].sel(output="t_flow", parameter="S")) == 0.5
        assert list(back["parameter"].values) == ["c_hat", "S", "phi1"]
        assert back["parameter"].attrs == {"long_name": "input"} and back["parameter"].dtype.kind == "U"
        assert back["largest"].dtype.kind == "U" and str(back["largest"].sel(output="t_flow").values) == "phi1"
    again = io.write_netcdf(io.read_netcdf(path), tmp_path / "again.nc")  # a read file writes back the same
    xr.testing.assert_identical(io.read_netcdf(again).drop_attrs(), io.read_netcdf(path).drop_attrs())
    with io.open_netcdf(path) as lazy:
        assert float(lazy["ST"].sel(output="t_e", parameter="phi1")) == 0.3


def test_a_label_dimension_name_already_taken_is_refused(tmp_path):
    ds = _dataset().assign_coords(output_index=("output", [0, 1]))
    with pytest.raises(ValueError, match="output_index already in the dataset"):
        io.write_netcdf(ds, tmp_path / "x.nc")


def test_missing_units_is_refused(tmp_path):
    ds = _dataset()
    ds["bare"] = ("sample", np.zeros(50))
    with pytest.raises(ValueError, match="bare lacks 'units'"):
        io.write_netcdf(ds, tmp_path / "x.nc")
    assert not list(tmp_path.iterdir())


def test_failed_write_leaves_no_file(tmp_path, monkeypatch):
    def boom(self, *args, **kwargs):
        with open(args[0], "wb") as f:
            f.write(b"half a file")
        raise OSError("disk full")

    monkeypatch.setattr(xr.Dataset, "to_netcdf", boom)
    with pytest.raises(OSError, match="disk full"):
        io.write_netcdf(_dataset(), tmp_path / "x.nc")
    assert not list(tmp_path.iterdir())


def test_overwrite_replaces_atomically(tmp_path):
    path = tmp_path / "x.nc"
    io.write_netcdf(_dataset(), path)
    ds = _dataset()
    ds["t_e"] = ds["t_e"] * 2
    io.write_netcdf(ds, path)
    np.testing.assert_array_equal(io.read_netcdf(path)["t_e"].values, ds["t_e"].values)
    assert [p.name for p in tmp_path.iterdir()] == ["x.nc"]


def test_written_files_are_world_readable(tmp_path):
    import stat

    path = io.write_netcdf(_dataset(), tmp_path / "x.nc")
    assert stat.S_IMODE(path.stat().st_mode) == 0o644


def _noise(n: int) -> xr.Dataset:
    rng = np.random.default_rng(0)  # random bits do not compress: the file needs its n x 8 bytes
    return xr.Dataset({"x": ("sample", rng.random(n), {"units": "1", "long_name": "noise"})})


def test_a_fault_while_writing_says_where_and_leaves_nothing(tmp_path, monkeypatch):
    """Issue 16: a fault while writing (here ENOSPC from the writer) ends with a message naming the file
    and the cause; nothing exists at the target, no temporary file is left, an older file is untouched."""
    import errno

    old = tmp_path / "sobol.nc"
    io.write_netcdf(_noise(10), old)
    before = old.read_bytes()

    def full(self, *args, **kwargs):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(xr.Dataset, "to_netcdf", full)
    with pytest.raises(io.WriteError, match=r"could not write .*new\.nc: No space left on device.*Nothing was written"):
        io.write_netcdf(_noise(10), tmp_path / "new.nc")
    with pytest.raises(io.WriteError, match=r"sobol\.nc: No space left on device"):
        io.write_netcdf(_noise(10), old)
    assert old.read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["sobol.nc"]


def test_other_errors_are_not_called_a_write_fault(tmp_path, monkeypatch):
    def broken(self, *args, **kwargs):
        raise RuntimeError("a bug, not the disk")

    monkeypatch.setattr(xr.Dataset, "to_netcdf", broken)
    with pytest.raises(RuntimeError, match="a bug, not the disk") as err:
        io.write_netcdf(_noise(10), tmp_path / "x.nc")
    assert not isinstance(err.value, io.WriteError) and list(tmp_path.iterdir()) == []


@pytest.mark.root
def test_a_really_full_disk(tmp_path):
    """The same on a real 256 kB file system (tmpfs; skipped where this process may not mount one)."""
    import shutil
    import subprocess

    mnt = tmp_path / "small"
    mnt.mkdir()
    if shutil.which("mount") is None or subprocess.run(["mount", "-t", "tmpfs", "-o", "size=256k", "tmpfs", str(mnt)],
                                                       capture_output=True).returncode:  # fmt: skip
        pytest.skip("cannot mount a small tmpfs here (needs root)")
    try:
        with pytest.raises(io.WriteError, match=r"could not write .*big\.nc: .*MB free there"):
            io.write_netcdf(_noise(100_000), mnt / "big.nc", compress=False)
        with pytest.raises(io.WriteError, match=r"big\.txt: No space left on device"):
            io.write_text("x" * 1_000_000, mnt / "big.txt")
        assert list(mnt.iterdir()) == []
    finally:
        subprocess.run(["umount", str(mnt)], check=True)


def test_a_failing_script_leaves_its_error_in_the_rule_log(tmp_path):
    """The rule's log, where Snakemake points first, holds the traceback (on a cluster stderr is
    elsewhere), and the error still fails the job."""
    log_file = tmp_path / "rule.log"
    rule = type("Snakemake", (), {"log": [str(log_file)]})()
    with pytest.raises(ValueError, match="refused at run time"):
        with io.rule_log(rule) as log:
            log("started")
            raise ValueError("refused at run time")
    lines = log_file.read_text().splitlines()
    assert lines[0] == "started"
    assert lines[1] == "Traceback (most recent call last):"
    assert lines[-1] == "ValueError: refused at run time"


def _parts(tmp_path, sizes):
    """Files of write_netcdf holding consecutive rows of one dataset with NaNs, a string coordinate and flags."""
    rng = np.random.default_rng(7)
    n = sum(sizes)
    t = rng.random((2, n))
    t[:, ::7] = np.nan
    ds = xr.Dataset(
        {
            "t_d": (("wave_speed", "sample"), t, {"long_name": "deposition time", "units": "1"}),
            "valid": (("wave_speed", "sample"), rng.random((2, n)) > 0.3, {"long_name": "valid", "units": "1"}),
            "block": ("sample", np.repeat(np.arange(n // 5 + 1), 5)[:n], {"long_name": "block", "units": "1"}),
        },
        coords={"sample": np.arange(n), "wave_speed": ["isothermal", "isentropic"]},
        attrs={"scene": "x"},
    )
    ds["phi1"] = ("sample", rng.random(n), {"long_name": "slope", "units": "degree"})  # after the coordinates
    edges = np.cumsum([0, *sizes])
    paths = [
        io.write_netcdf(ds.isel(sample=slice(a, b)), tmp_path / f"{i:03d}.nc")
        for i, (a, b) in enumerate(zip(edges[:-1], edges[1:], strict=True))
    ]
    return ds, paths


def test_concat_copies_the_chunks_into_the_file_a_concatenation_writes(tmp_path):
    ds, paths = _parts(tmp_path, [40, 40, 40])
    out = io.concat_netcdf(paths, tmp_path / "all.nc", {"scene": "x", "shards": 3}, provenance={"seed": 3})
    back = io.read_netcdf(out)
    assert back.attrs["shards"] == 3 and back.attrs["seed"] == 3 and back.attrs["Conventions"].startswith("CF")
    with netCDF4.Dataset(out) as nc, netCDF4.Dataset(paths[0]) as part:
        # the parts' chunks, copied, not recompressed: raw random t_d, compressed flags
        for name, zlib in (("t_d", False), ("valid", True), ("block", True)):
            assert nc[name].chunking() == part[name].chunking() and nc[name].filters()["zlib"] is zlib, name
    written = io.write_netcdf(xr.concat([io.read_netcdf(p) for p in paths], "sample"), tmp_path / "r.nc")
    reference = io.read_netcdf(written)
    with netCDF4.Dataset(out) as a, netCDF4.Dataset(written) as b:
        assert list(a.variables) == list(b.variables)  # in the order xarray writes a concatenation
    for name, var in reference.variables.items():
        got = back[name]
        assert got.dtype == var.dtype and got.dims == var.dims and got.attrs == var.attrs, name
        assert np.array_equal(got.values, var.values, equal_nan=var.dtype.kind == "f"), name
    assert np.isnan(back["t_d"].values).sum() == np.isnan(ds["t_d"].values).sum() > 0


def test_a_concatenation_says_how_to_open_it_as_write_netcdf_does(tmp_path):
    _, paths = _parts(tmp_path, [40, 40])
    out = io.concat_netcdf(paths, tmp_path / "all.nc", {"scene": "x"})
    with netCDF4.Dataset(out) as nc, netCDF4.Dataset(paths[0]) as part:
        assert nc.getncattr("how_to_open") == part.getncattr("how_to_open") == io.how_to_open(["wave_speed"])
    assert 'swap_dims(wave_speed_index="wave_speed")' in io.how_to_open(["wave_speed"])


def test_concat_declines_parts_whose_chunks_cannot_tile(tmp_path):
    _, paths = _parts(tmp_path, [40, 41, 40])
    assert io.concat_netcdf(paths, tmp_path / "all.nc", {}) is None
    assert not (tmp_path / "all.nc").exists()
