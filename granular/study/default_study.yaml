# The default study: are t_e and t_d much shorter than the flux relaxation time t_flow
# across the parameter space? Run with `snakemake -c2`; write your own study as a file of the same
# shape and run `snakemake -c2 --configfile my_study.yaml` (it is merged onto this one: set an entry
# to null to remove it, or a key inside an entry: `xi: {distribution: constant, value: 0.0, lower: null,
# upper: null}`). Every key, its default and its rule: config/README.md.
study: default
seed: 20160524            # scrambled Sobol' sequence, bootstrap and audit subsample; same seed => same numbers
N: 1024                   # base sample size (a power of two): N (D + 2) = 8192 model runs per scene
N_base: null              # N under a name --config takes (not N=): --config study=wide N_base=2048
second_order: false       # S2 doubles the model runs to N (2 D + 2)
fidelity: adaptive        # closed_form | reduced | full | adaptive (reduced everywhere, full where it matters)
rtol: 1.0e-8              # relative tolerance of the full model's integrator (full and adaptive)
wave_speed: isothermal    # isothermal | isentropic | [isothermal, isentropic] (deposition scenes only)
shards: 1                 # evaluation jobs per scene. 1: a scene is one job; more: sample, the shards, gather
                          # and analyse (for a cluster or large N: locally every job pays its imports)
invalid_samples: refuse   # refuse a box that crosses the validity limit tan(phi1) < k(e), or drop blocks
keep: all                 # all | partials: a sharded study may drop samples.nc, ensemble.nc and the shards'
                          # runs once analysed, keeping the shards' partial sums and the results (largest N)
dummy_parameter: true     # a parameter the model ignores; its index is the noise floor
progress_seconds: 10.0    # a shard logs its progress this often

sobol:
  confidence_level: 0.95  # of the confidence intervals
  interval: replicates    # replicates (Student-t over independent scramblings; calibrated) | bootstrap
  replicates: 4           # R independent scramblings of N / R base rows (a power of two, N / R >= 8)
  bootstrap: 200          # bootstrap resamples (interval: bootstrap)
  transform: none         # none | log10 (indices of log10 of each output)
  outputs: standard       # which outputs get indices: standard and/or t_wave, q_inf, bed_change, t_bed, ... (config/README.md)
  target:                 # accuracy on demand (docs/study.md): N doubles until the indices are known to +- halfwidth
    halfwidth: null       # null: the fixed N above; e.g. 0.01: start at N, stop when every judged index is that close
    indices: [S1, ST]     # the index kinds judged
    outputs: all          # the outputs judged (all analysed, or names as in sobol.outputs)
    N_max: 65536          # budget: the largest N ...
    wall_seconds: null    # ... and the wall time per scene (null: none)
    correction: true      # against optional stopping: the previous look, halved, must agree

separation:
  threshold: 0.01         # "much shorter": two orders of magnitude, t_wave / t_flow < 0.01
  quantiles: [0.5, 0.9, 0.99, 0.999]
  n_worst: 10             # worst cases stored with their parameter values
  bins: 10                # equal-count bins per parameter for the worst ratio against each parameter
  fail: false             # true: the workflow fails when the claim does not hold in some scene

figures:
  format: png             # png | pdf | svg

adaptive:                 # fidelity adaptive (threshold also judges the full model's t_bed at fidelity full)
  threshold: 0.01         # the full model runs where t_wave / t_flow exceeds this ...
  audit_fraction: 0.01    # ... on this seeded fraction of all samples, and everywhere if the audit finds
                          # the bed lagging (t_bed > threshold t_flow, or leaving mu_b = alpha) where the ratio is below it

scenes:                   # the paper's two steps (Sec. III, Figs. 1-2)
  erosion: {kind: step, phi0: 28.0, phi1: 29.0}
  deposition: {kind: step, phi0: 28.0, phi1: 27.0}
  # and two that span the slopes (Fig. 3 is a scan over phi1): the slope phi1 is an uncertain
  # input. Deposition from 28 deg down to just above the angle of repose (tan 21.80 deg = alpha = 0.4),
  # where the flow left is thin and t_d / t_flow is largest ...
  ease: {kind: step, phi0: 28.0, phi1: {distribution: uniform, lower: 22.0, upper: 27.5}}
  # ... and erosion from 28 deg up to near the dense limit k (tan 29.55 deg = k(0.62), Eq. 16).
  steepen: {kind: step, phi0: 28.0, phi1: {distribution: uniform, lower: 28.5, upper: 29.5}}

parameters:               # the uncertain parameters; the others keep the paper's values (Sec. III)
  # c-hat is "a material coefficient of order 1, taken here to be 0.5" (Eq. 15, after Ref. [18]);
  # a factor of two either side of the paper's value.
  c_hat: {distribution: uniform, lower: 0.25, upper: 1.0}
  # xi spans its whole physical range, perfect slip (0, the paper's value) to perfect stick (1), Eq. (5).
  xi: {distribution: uniform, lower: 0.0, upper: 1.0}
  # S = G / (rho_s g d): 1e9 for 0.53 mm glass (Sec. III); four decades span soft polymer beads of a
  # centimetre (G ~ 1 GPa: 1e7) to fine stiff powders (glass at 50 um: ~2e10) with margin.
  S: {distribution: loguniform, lower: 1.0e+7, upper: 1.0e+11}
  # Z: 5 in the paper; 4 (isostatic frictional packing) to 6 (isostatic frictionless packing).
  Z: {distribution: uniform, lower: 4.0, upper: 6.0}
  # e is an effective restitution that absorbs friction (Sec. II A, Ref. [17]); 0.6 in the paper. The
  # upper bound keeps the box inside the model: k(0.62) = 0.567 > tan(29 deg) = 0.554 (k(e) = tan 29 deg
  # at e = 0.640, Eq. 16); the lower bound 0.55 allows more dissipation than the paper assumes.
  e: {distribution: uniform, lower: 0.55, upper: 0.62}
