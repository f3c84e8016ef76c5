"""The conda environment of the rules finds the package from any working directory: its pip line names
${GRANULAR_ROOT}, which the Snakefile sets to its own directory. Checked the way conda runs it (pip on a
requirements file beside Snakemake's copy of the env file) and, where conda exists, with --sdm conda."""

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

pytestmark = pytest.mark.packaging

ROOT = Path(__file__).resolve().parents[2]
ENV = ROOT / "workflow" / "envs" / "granular.yaml"


def _pip_lines():
    deps = yaml.safe_load(ENV.read_text())["dependencies"]
    return next(d["pip"] for d in deps if isinstance(d, dict))


def test_snakefile_sets_the_root_the_env_file_names():
    assert _pip_lines() == ["${GRANULAR_ROOT}[workflow]"]
    assert "os.environ.update(GRANULAR_ROOT=workflow.basedir)" in (ROOT / "Snakefile").read_text()


@pytest.mark.parametrize("root_set", [True, False])
def test_pip_resolves_the_package_from_a_copy_elsewhere(tmp_path, root_set):
    """As conda does: the pip lines in a requirements file in another directory, pip run from there."""
    copy_dir = tmp_path / "elsewhere" / ".snakemake" / "conda"
    copy_dir.mkdir(parents=True)
    req = copy_dir / "condaenv.requirements.txt"
    req.write_text("\n".join(_pip_lines()) + "\n")
    env = {k: v for k, v in os.environ.items() if k != "GRANULAR_ROOT"}
    if root_set:
        env["GRANULAR_ROOT"] = str(ROOT)
    cmd = [sys.executable, "-m", "pip", "install", "--dry-run", "--no-deps", "-r", str(req)]
    proc = subprocess.run(cmd, cwd=copy_dir, capture_output=True, text=True, env=env, timeout=600)
    if root_set:
        assert proc.returncode == 0, proc.stderr[-3000:]
        assert "granular" in proc.stdout
    else:
        assert proc.returncode != 0  # the variable is what makes it work


@pytest.mark.skipif(shutil.which("conda") is None, reason="conda is not installed on this machine")
def test_sdm_conda_from_another_working_directory(tmp_path):
    cmd = [sys.executable, "-m", "snakemake", "-s", str(ROOT / "Snakefile"), "-d", str(tmp_path), "-c2",
           "--sdm", "conda", "--configfile", str(ROOT / ".test" / "config" / "config.yaml")]  # fmt: skip
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=3600)
    assert proc.returncode == 0, proc.stderr[-5000:]
