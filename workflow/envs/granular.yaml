# The software of every rule, for `snakemake --sdm conda`. pyproject.toml stays the single
# dependency source: this environment is Python plus pip installing the package (with the
# workflow extra) from the repository root, two levels up from this file.
channels:
  - conda-forge
dependencies:
  - python>=3.10,<3.14
  - pip
  - pip:
      - "../..[workflow]"
