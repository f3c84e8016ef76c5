"""Compute the curves of one of the paper's figures and write them as netCDF (rule paper_curves).

``main(kind, path_out, parameters, **options)`` is importable and testable without Snakemake.
"""

import os
import tempfile
from pathlib import Path

import granular
from granular import paper

KINDS = {
    "steps": paper.step_curves,  # Figs. 1 and 2
    "timescales": paper.timescale_curves,  # Fig. 3
    "from_rest": paper.from_rest_curves,  # Fig. 4
}
# options each kind accepts (the rest of the paper config is ignored for that kind)
OPTIONS = {
    "steps": ("t_end", "n_out", "wave_speed", "phi0", "phi1_erosion", "phi1_deposition"),
    "timescales": ("phi0", "n", "margin", "with_full"),
    "from_rest": ("t_end", "n_out", "phi1"),
}


def main(kind: str, path_out, parameters: dict | None = None, **options) -> Path:
    """Compute the ``kind`` curves ('steps', 'timescales' or 'from_rest') and write them to ``path_out``."""
    if kind not in KINDS:
        raise ValueError(f"paper_curves: kind = {kind!r} is not one of {tuple(KINDS)}")
    params = granular.Parameters(**(parameters or {}))
    kwargs = {k: v for k, v in options.items() if k in OPTIONS[kind] and v is not None}
    ds = KINDS[kind](params, **kwargs)
    return write(ds, path_out, {"paper_curves": kind, **{f"option_{k}": str(v) for k, v in kwargs.items()}})


def write(ds, path_out, extra: dict) -> Path:
    """Write through granular.io when it is there; else atomically here (temporary file + os.replace)."""
    try:
        from granular import io
    except ImportError:
        io = None
    if io is not None:
        return io.write_netcdf(ds, path_out, io.provenance(**extra))
    path = Path(path_out)
    path.parent.mkdir(parents=True, exist_ok=True)
    out = ds.copy()
    out.attrs.update(extra)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    os.close(fd)
    try:
        out.to_netcdf(tmp)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


if __name__ == "__main__" and "snakemake" in globals():
    import contextlib

    sm = globals()["snakemake"]
    with open(sm.log[0], "w") as log, contextlib.redirect_stderr(log), contextlib.redirect_stdout(log):
        main(sm.params.kind, sm.output[0], sm.params.parameters, **sm.params.options)
