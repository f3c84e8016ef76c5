"""Benchmark: one HDF5 binding or two. The package writes and reads its files through netCDF4 (xarray's
``netcdf4`` engine) and joins shards with h5py's direct chunk I/O; h5netcdf would do both through h5py.

Run ``python -m benchmarks.hdf5_bindings [--rows 2**18]`` (needs ``pip install h5netcdf``). For each
engine, alternating, each in a fresh process: the CPU of importing it (with xarray), of writing an
ensemble-like dataset (``--rows`` rows, 14 float columns, zlib level 1 with shuffle, the package's
settings) and of reading it back, and whether the values read back equal the written ones bit for bit.
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import tempfile

_CHILD = r"""
import json, sys, time
engine, path, rows = sys.argv[1], sys.argv[2], int(sys.argv[3])
t = time.process_time()
import numpy as np, xarray as xr
if engine == "netcdf4":
    import netCDF4, h5py  # noqa: F401 (the package imports both: netCDF4 for files, h5py for the join)
else:
    import h5netcdf  # noqa: F401
imp = time.process_time() - t
rng = np.random.default_rng(0)
ds = xr.Dataset({f"v{i}": ("sample", rng.lognormal(size=rows)) for i in range(14)})
enc = {n: {"zlib": True, "complevel": 1, "shuffle": True, "chunksizes": (min(rows, 2**16),)} for n in ds}
if engine == "h5netcdf":
    enc = {n: {"compression": "gzip", "compression_opts": 1, "shuffle": True, "chunksizes": (min(rows, 2**16),)} for n in ds}
t = time.process_time()
ds.to_netcdf(path, engine=engine, encoding=enc)
write = time.process_time() - t
t = time.process_time()
with xr.open_dataset(path, engine=engine) as back:
    back = back.load()
read = time.process_time() - t
same = all(np.array_equal(back[n].values, ds[n].values) for n in ds)
print(json.dumps({"import": imp, "write": write, "read": read, "same": same}))
"""


def run_once(engine: str, rows: int) -> dict:
    with tempfile.TemporaryDirectory() as tmp:
        out = subprocess.run([sys.executable, "-c", _CHILD, engine, f"{tmp}/f.nc", str(rows)],
                             capture_output=True, text=True, check=True)  # fmt: skip
    return json.loads(out.stdout)


def main(argv=None) -> dict:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--rows", type=int, default=2**18)
    p.add_argument("--rounds", type=int, default=5)
    a = p.parse_args(argv)
    runs = {"netcdf4": [], "h5netcdf": []}
    for _ in range(a.rounds):
        for engine in runs:
            runs[engine].append(run_once(engine, a.rows))
    print(f"{a.rows} rows x 14 columns, {a.rounds} rounds, CPU seconds (median)")
    print(f"{'engine':10} {'import':>7} {'write':>7} {'read':>7}  values")
    for engine, rs in runs.items():
        med = {k: statistics.median(r[k] for r in rs) for k in ("import", "write", "read")}
        same = "bit for bit" if all(r["same"] for r in rs) else "DIFFER"
        print(f"{engine:10} {med['import']:7.3f} {med['write']:7.3f} {med['read']:7.3f}  {same}")
    n4, h5 = ({k: statistics.median(r[k] for r in runs[e]) for k in ("import", "write", "read")} for e in runs)
    print("h5netcdf / netcdf4: " + ", ".join(f"{k} {h5[k] / n4[k]:.2f}" for k in n4))
    return runs


if __name__ == "__main__":
    main()
