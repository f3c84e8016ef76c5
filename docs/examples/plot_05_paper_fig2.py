"""
The paper's Fig. 2: the flux after a step
==========================================

``granular.paper`` recomputes the paper's figures as datasets
(``granular.paper.curves.step_curves``) and draws them from those datasets
(``granular.paper.figures.plot_flux``), as ``snakemake -c2 paper`` does (with more output times).
"""

from granular.paper import curves, figures

steps = curves.step_curves(n_out=301)
print(steps.case.values, steps.sizes)

# %%
fig = figures.plot_flux(steps)
