"""Benchmarks of granular, one module each, run as ``python -m granular.bench.<name>``.

* :mod:`granular.bench.pipeline`: what the sharded pipeline (sample, shards, gather, analyse) costs
  beside the model, and how each stage grows with N.
"""
