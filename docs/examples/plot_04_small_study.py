"""
A small study from Python, with its figures
===========================================

:func:`granular.run_study` runs a study in this process through the workflow's own steps and
returns its datasets; the figures are functions of those datasets (``granular.plotting``), so
they can be drawn in a notebook without files.
"""

import matplotlib.pyplot as plt

import granular
from granular import plotting


def show(fig):
    """Hand a figure made outside pyplot (the study's figures are) to pyplot, so that it is shown."""
    manager = plt.figure().canvas.manager
    manager.canvas.figure = fig
    fig.set_canvas(manager.canvas)


small = {"study": "small", "N": 128, "scenes": {"ease": None, "steepen": None}}  # the paper's two steps
result = granular.run_study(small, log=lambda line: None)
print("\n".join(result.verdict))

# %%
# Sobol' indices of the erosion step, with their 95 % intervals:

show(plotting.sobol_indices(result["erosion"].sobol))

# %%
# The ratio t_d / t_flow over the box, against the 1 % threshold:

show(plotting.ratio_distribution(result["deposition"].separation))

# %%
# And the largest ratio against each parameter:

show(plotting.worst_ratio(result["deposition"].separation))
