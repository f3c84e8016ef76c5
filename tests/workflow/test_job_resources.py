"""The rules ask SLURM (any executor) for the memory the study's estimate gives each job: a shard's
falls with the shard count, gather's and analyse's follow the whole design."""

import math
import os
import re
import shutil
from pathlib import Path

import pytest

from granular import study
from tests import snakemake_cli

ROOT = Path(__file__).resolve().parents[2]


def dry_run_mem_mb(tmp_path: Path, config: list[str]) -> dict[tuple[str, str], int]:
    """(rule, scene) -> the mem_mb a dry run of the workflow in a copy under tmp_path gives the job."""
    shutil.copy(ROOT / "Snakefile", tmp_path)
    for name in ("workflow", "config", "profiles"):
        if (ROOT / name).exists():
            shutil.copytree(ROOT / name, tmp_path / name)
    env = {**os.environ, "PYTHONWARNINGS": ""}
    proc = snakemake_cli.run(["-n", "--config", *config], cwd=tmp_path, env=env, timeout=300)
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-2000:]
    out = {}
    for job in re.split(r"\n(?=(?:local)?rule )", proc.stdout):
        rule = re.match(r"(?:local)?rule (\w+):", job)
        scene = re.search(r"wildcards: scene=(\w+)", job)
        mem = re.search(r"resources: .*\bmem_mb=(\d+)", job)
        if rule and scene and mem:
            out[(rule.group(1), scene.group(1))] = int(mem.group(1))
    return out


@pytest.mark.slow
def test_each_sharded_job_asks_for_its_own_estimate(tmp_path):
    config = ["study=mem", "N_base=1048576", "second_order=true", "shards=4"]
    mem = dry_run_mem_mb(tmp_path, config)
    s = study.default_study().replace(N=2**20, second_order=True, shards=4)
    for rule, job in (("evaluate_shard", "shard"), ("gather", "gather"), ("analyse", "analyse")):
        for scene in s.scenes:
            want = max(1000, math.ceil(study.job_memory(s, scene, job) / 1e6))
            assert mem[(rule, scene)] == want, (rule, scene)
    # a shard holds 2^18 base rows; analyse the shards' partial results and at most two sets of kept samples
    assert mem[("analyse", "erosion")] < mem[("evaluate_shard", "erosion")]
