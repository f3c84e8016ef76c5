"""
The README's example
====================

The time scales of the paper's erosion step, for one parameter set and for an ensemble of 1000 bed
stiffnesses at once.
"""

import numpy as np

import granular

p = granular.Parameters()  # the paper's values (Sec. III)
erosion = granular.Scene.step(phi0=28.0, phi1=29.0)
ts = granular.timescales(erosion, p, fidelity="reduced")
print(float(ts.t_e), float(ts.t_flow))  # ~1.0e-3 and ~67 time units

# %%
# Any field of :class:`granular.Parameters` may be an array: one call evaluates the whole ensemble.

ens = granular.Parameters(S=np.logspace(6, 12, 1000))
full = granular.timescales(erosion, ens, fidelity="full")
print(full.t_flow.max().item())

# %%
# The result is an :class:`xarray.Dataset`: every variable has its long name and scale.

ax = (full.t_e / full.t_flow).plot(xscale="log", yscale="log", figsize=(6, 3.5))[0].axes
ax.set_xlabel("bed stiffness S")
ax.set_ylabel("t_e / t_flow")
ax.figure.tight_layout()
