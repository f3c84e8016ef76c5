"""
1. Install, and the default study's verdict
============================================

Install the package with its workflow into a fresh virtual environment, build the compiled kernels
once, and run the default study (the README's main command):

.. code-block:: bash

    python3 -m venv .venv && . .venv/bin/activate
    python -m pip install -e ".[workflow]" && python -m granular.precompile && snakemake -c2

``snakemake -c2`` writes ``results/default/`` and ends with one line per scene, in
``results/default/verdict.txt``. The same study runs inside Python with :func:`granular.run_study`,
through the same steps and with the same numbers. Here it runs at N = 256 base rows (the default is
1024), into a temporary directory, with its figures.
"""

import tempfile
from pathlib import Path

import granular

out = Path(tempfile.mkdtemp(prefix="granular-tutorial-"))
study = {"study": "tutorial", "N": 256}  # the default study, at a quarter of its N
result = granular.run_study(study, out / "tutorial", figures=True, log=lambda line: None)

# %%
# The verdict
# -----------
# One line per scene, then a summary: does the wave time (t_e for erosion, t_d for deposition) stay
# below 1 % of the flux relaxation time t_flow everywhere in the box? The default study has the
# paper's two steps (``erosion`` 28° → 29°, ``deposition`` 28° → 27°) and two scenes whose final
# slope is uncertain (``ease``, ``steepen``).

print("\n".join(result.verdict))
print("claim holds everywhere:", result.holds)

# %%
# What drives the time scales
# ---------------------------
# Each scene's Sobol' indices are an :class:`xarray.Dataset`; the total-order index ``ST`` of each
# uncertain input on the ratio t_e / t_flow, with the half-width of its 95 % interval:

sobol = result["erosion"].sobol
ratio = sobol.sel(output="t_e_over_t_flow")
print(ratio[["ST", "ST_conf"]].to_dataframe()[["ST", "ST_conf"]])

# %%
# The figures
# -----------
# With ``figures=True`` each scene gets the workflow's figures in ``<scene>/figures/``:

import matplotlib.image as mpimg  # noqa: E402
import matplotlib.pyplot as plt  # noqa: E402


def show(path):
    """Show a PNG the study wrote, at its own size."""
    image = mpimg.imread(path)
    fig = plt.figure(figsize=(image.shape[1] / 130, image.shape[0] / 130), dpi=130)
    fig.figimage(image)


print(sorted(p.name for p in (out / "tutorial" / "erosion" / "figures").iterdir()))

# %%
# The indices of the erosion step, with their 95 % intervals (open markers: not distinguishable
# from zero):

show(result["erosion"].figures["indices"])

# %%
# The ratio against the uncertain final slope of the ``ease`` scene: the claim fails where the
# final flow is thin.

show(result["ease"].figures["ratio_angle"])

# %%
# Where the claim fails in ``ease``: the samples over the two inputs that decide the failure, and
# the box (found by PRIM) that holds it.

show(result["ease"].figures["failure_region"])
