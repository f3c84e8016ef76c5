"""
2. A study of your own
======================

A study file holds only what differs from the default study (``config/config.yaml``); ``null``
removes an entry. Written as a dict it is the same: here one erosion step to 29.3°, a start from
rest, the yield stress ratio ``alpha`` (tan of the angle of repose) made uncertain and ``xi``
fixed. On the command line the same
study is ``snakemake -c2 --configfile my_study.yaml``
(see :doc:`/howto/own_study` and every key in :doc:`/reference/config`).
"""

import granular

mine = {
    "study": "steep",
    "N": 256,
    "scenes": {
        "erosion": None,
        "deposition": None,
        "ease": None,
        "steepen": None,
        "steep": {"kind": "step", "phi0": 28.0, "phi1": 29.3},
        "start": {"kind": "from_rest", "phi1": 28.85},
    },
    "parameters": {
        "alpha": {"distribution": "uniform", "lower": 0.38, "upper": 0.42},
        "xi": {"distribution": "constant", "value": 0.0, "lower": None, "upper": None},
    },
}
result = granular.run_study(mine, log=lambda line: None)
print("\n".join(result.verdict))

# %%
# The study is checked before anything runs: a box the model cannot run is refused, naming the bound
# to move. Here ``alpha`` up to 0.5 would stop the flow before the step (tan 28° = 0.53 is the
# largest friction a flow at 28° can have) for part of the box:

from granular.study import ConfigError  # noqa: E402

try:
    wide = {"alpha": {"distribution": "uniform", "lower": 0.38, "upper": 0.6}}
    granular.run_study({**mine, "parameters": wide})
except ConfigError as err:
    print("refused:", err)

# %%
# The indices of the start from rest: with ``alpha`` uncertain, which inputs matter for the flux
# relaxation time?

st = result["start"].sobol.ST.sel(output="t_flow")
print(st.round(4).to_series())
