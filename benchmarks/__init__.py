"""Benchmarks of granular, kept out of the package (the wheel does not ship them): one module each, run
from the repository's root as ``python -m benchmarks.<name>``.

* :mod:`benchmarks.pipeline`: what the sharded pipeline (sample, shards, gather, analyse) costs
  beside the model, and how each stage grows with N.
* :mod:`benchmarks.adaptive`: accuracy on demand, the sequential Sobol' study beside OpenTURNS'
  ``SobolSimulationAlgorithm`` asked for the same half-width (the ``bench`` extra).
* :mod:`benchmarks.figures`: the CPU of one scene's figures, this checkout against another.
* :mod:`benchmarks.coverage`: how often the sequential study's final intervals cover the truth, with and
  without the correction for optional stopping (docs/howto/accuracy_on_demand.md's table).

``python -m granular.accuracy`` stays in the package: it is the command-line side of the accuracy
target's ``benchmark.json`` (rule ``accuracy_benchmark``, :mod:`granular.accuracy.benchmark`).
"""
