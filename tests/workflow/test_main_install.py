"""The README's main-job command from its install alone (`pip install -e ".[workflow]"` in a fresh virtual
environment, no test extras): `python -m granular.precompile`, the workflow, and `snakemake --report`.
The install is made by this environment's pip (`pip --python`, pip >= 22.3), not by the new venv's
bundled one."""

import os
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

pytestmark = [pytest.mark.slow, pytest.mark.packaging]

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def main_install(tmp_path_factory) -> Path:
    venv = tmp_path_factory.mktemp("main-install") / "venv"
    subprocess.run([sys.executable, "-m", "venv", "--without-pip", str(venv)], check=True, timeout=300)
    python = venv / "bin" / "python"
    # the README's first command, minus the run, by this environment's pip into the new one (pip
    # --python): the venv's bundled pip is older and slower for the same packages (docs/performance.md);
    # pip's cache makes a repeat cheap, and --no-compile leaves the bytecode to the first import
    proc = subprocess.run(
        [sys.executable, "-m", "pip", "--python", str(python), "install", "--quiet", "--no-compile"]
        + ["-e", f"{ROOT}[workflow]"],
        capture_output=True,
        text=True,
        timeout=1200,
    )
    if proc.returncode != 0:
        raise AssertionError(f"the main-job install failed:\n{proc.stdout[-3000:]}\n{proc.stderr[-3000:]}")
    return python


def test_report_works_from_the_main_job_install(main_install, tmp_path):
    # a clean environment: nothing of the test venv may leak in
    env = {k: v for k, v in os.environ.items() if not k.startswith(("PYTHON", "VIRTUAL_ENV"))}
    env["PATH"] = f"{main_install.parent}{os.pathsep}{env.get('PATH', '')}"
    snakemake = [str(main_install), "-m", "snakemake", "-s", str(ROOT / "Snakefile"), "-d", str(tmp_path)]
    # the tiny study, one scene in one job (the other scenes' jobs are the same rules)
    study = {**yaml.safe_load((ROOT / ".test" / "config" / "config.yaml").read_text()), "shards": 1}
    study["scenes"] = {"deposition": None, "ease": None, "steepen": None}
    (tmp_path / "study.yaml").write_text(yaml.safe_dump(study))
    tiny = ["--configfile", str(tmp_path / "study.yaml")]
    pre = subprocess.run(
        [str(main_install), "-m", "granular.precompile"], capture_output=True, text=True, env=env, timeout=900
    )
    assert pre.returncode == 0, pre.stderr[-3000:]
    for args in (["-c2"], ["--report", str(tmp_path / "report.html")]):
        proc = subprocess.run([*snakemake, *args, *tiny], capture_output=True, text=True, env=env, timeout=900)
        assert proc.returncode == 0, f"snakemake {args[0]} failed:\n{proc.stdout[-3000:]}\n{proc.stderr[-3000:]}"
    html = (tmp_path / "report.html").read_text(errors="ignore")
    assert "indices.png" in html and "verdict.txt" in html
    assert (tmp_path / "results/tiny/erosion/figures/indices.png").exists()
    assert not (tmp_path / "results/tiny/deposition").exists()
