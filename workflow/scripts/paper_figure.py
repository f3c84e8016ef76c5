"""Draw one of the paper's figures from its netCDF curves and write it as PNG (rule paper_figure).

``main(figure, path_in, path_out)`` is importable and testable without Snakemake.
"""

from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import xarray as xr  # noqa: E402

from granular import paper  # noqa: E402

FIGURES = {
    "fig1_bed": paper.plot_bed,
    "fig2_flux": paper.plot_flux,
    "fig3_timescales": paper.plot_timescales,
    "fig4_from_rest": paper.plot_from_rest,
}


def main(figure: str, path_in, path_out, dpi: int = 100) -> Path:
    """Draw ``figure`` (a key of FIGURES) from the curves in ``path_in`` and save it to ``path_out``."""
    if figure not in FIGURES:
        raise ValueError(f"paper_figure: figure = {figure!r} is not one of {tuple(FIGURES)}")
    with xr.open_dataset(path_in) as ds:
        fig = FIGURES[figure](ds.load())
    path = Path(path_out)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.tmp.png")
    try:
        fig.savefig(tmp, dpi=dpi)
        tmp.replace(path)
    finally:
        plt.close(fig)
        tmp.unlink(missing_ok=True)
    return path


if __name__ == "__main__" and "snakemake" in globals():
    import contextlib

    sm = globals()["snakemake"]
    with open(sm.log[0], "w") as log, contextlib.redirect_stderr(log), contextlib.redirect_stdout(log):
        main(sm.wildcards.figure, sm.input[0], sm.output[0])
