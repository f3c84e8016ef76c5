# What the reduced model cannot see: the default study at full fidelity. On the slow manifold
# t_flow does not depend on xi, S or Z at all; the full bed-flow model shows how small their indices
# really are. Run with
#   snakemake -c2 --configfile config/full_fidelity.yaml
# (merged onto config/config.yaml; results in results/full_fidelity/).
study: full_fidelity
fidelity: full
# The indices of xi, S, Z on t_flow agree to four digits at rtol 1e-8, 1e-10 and 1e-12; but the output
# t_flow_minus_t_flow_reduced (what the bed transient adds after 28 -> 29 deg: median 3e-8, at most
# 1.5e-7) needs 1e-10: at the default 1e-8 the integrator's own error in t_flow (median 3e-7, at most
# 5e-7, against rtol 1e-12) is larger than it.
rtol: 1.0e-10
# The paper's two steps only: the scenes that span the slopes (ease, steepen) stay at the default's
# adaptive fidelity; full fidelity over them would run the full model on 18 432 more samples.
scenes:
  ease: null
  steepen: null
