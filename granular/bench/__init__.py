"""Benchmarks of granular, one module each, run as ``python -m granular.bench.<name>``.

* :mod:`granular.bench.pipeline`: what the sharded pipeline (sample, shards, gather, analyse) costs
  beside the model, and how each stage grows with N.
* :mod:`granular.bench.adaptive`: accuracy on demand, the sequential Sobol' study beside OpenTURNS'
  ``SobolSimulationAlgorithm`` asked for the same half-width (model runs, wall time, real error, coverage).
"""
