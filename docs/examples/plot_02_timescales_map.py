"""
A map of the time scales over two inputs
========================================

Fields given as :class:`xarray.DataArray` broadcast by their dimension names: a grid of the bed
stiffness ``S`` and the restitution coefficient ``e`` is one call of :func:`granular.timescales`,
and the result keeps both dimensions and their coordinates.
"""

import matplotlib.pyplot as plt
import numpy as np
import xarray as xr

import granular

S = np.logspace(7, 11, 41)
e = np.linspace(0.5, 0.62, 25)
grid = granular.Parameters(S=xr.DataArray(S, coords={"S": S}), e=xr.DataArray(e, coords={"e": e}))
erosion = granular.Scene.step(28.0, 29.0)
ts = granular.timescales(erosion, grid)
print(ts.t_e.sizes)

# %%
# The erosion time t_e depends on S alone (Eq. 28), the flux relaxation time on e (through the
# steady flows); their ratio shows both.

fig, axes = plt.subplots(1, 2, figsize=(10, 3.8), layout="constrained")
ts.t_e.plot(ax=axes[0], xscale="log", x="S")
(ts.t_e / ts.t_flow).rename("t_e / t_flow").plot(ax=axes[1], xscale="log", x="S")
axes[0].set_title("erosion time t_e")
axes[1].set_title("t_e / t_flow")

# %%
# A slice is plain xarray:

print(ts.t_e.sel(e=0.6, method="nearest").isel(S=[0, 20, 40]).values)
