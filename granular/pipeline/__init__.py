"""The study's pipeline: its rules as functions of files, and the whole study from Python.

- :mod:`.steps`: one function per workflow rule (sample, evaluate a shard, gather, analyse, a scene in
  one job, the verdict); each reads its inputs, calls :mod:`granular.study` and writes its outputs
  through :mod:`granular.io`.
- :mod:`.sequential_steps`: the rules of a sharded study run to ``sobol.target``, look by look.
- :mod:`.run`: :func:`granular.run_study`, the whole study in one process, without Snakemake.
"""
