"""Imported once by the forkserver of tests/snakemake_cli.py: Snakemake's command line and its plugin
registries (which its argument parser fills), the part of each command's start the forks share."""

import snakemake.cli

snakemake.cli.get_argument_parser()
