"""
A trajectory
============

:func:`granular.simulate` integrates one trajectory: the flux q(t), the bed b(t), the flow depth
H(t) and the basal friction μ_b(t). Here the paper's deposition step 28° → 27° with the full
switching bed–flow model, beside the reduced slow-manifold model.
"""

import matplotlib.pyplot as plt

import granular

p = granular.Parameters()
deposition = granular.Scene.step(28.0, 27.0)
full = granular.simulate(deposition, p, fidelity="full", t_end=300)
reduced = granular.simulate(deposition, p, fidelity="reduced", t_end=300)
print(list(full.data_vars))

# %%
# The flux relaxes to its new steady value; on this scale the two fidelities are one curve, because
# the bed reaches the slow manifold μ_b = α within a tiny fraction of t_flow.

fig, axes = plt.subplots(1, 2, figsize=(10, 3.6), layout="constrained")
full.q.plot(ax=axes[0], label="full")
reduced.q.plot(ax=axes[0], linestyle="--", label="reduced")
axes[0].legend()
full.H.plot(ax=axes[1])
axes[0].set_title("flux q(t)")
axes[1].set_title("flow depth H(t)")
