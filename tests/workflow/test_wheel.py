"""An installed (not editable) package has what it needs outside the checkout (the default study) and
nothing the checkout keeps beside it (the benchmarks)."""

import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

pytestmark = pytest.mark.packaging

ROOT = Path(__file__).resolve().parents[2]


def test_the_default_study_loads_from_a_built_wheel(tmp_path):
    proc = subprocess.run(
        [sys.executable, "-m", "pip", "wheel", "--quiet", "--no-deps", str(ROOT), "-w", str(tmp_path / "dist")],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    (wheel,) = (tmp_path / "dist").glob("granular-*.whl")
    site = tmp_path / "site"
    with zipfile.ZipFile(wheel) as zf:
        names = zf.namelist()
        assert "granular/study/default_study.yaml" in names
        benchmarks = [n for n in names if n.startswith(("benchmarks/", "granular/bench/"))]
        assert not benchmarks, f"the wheel ships benchmarks: {benchmarks}"
        assert "granular/accuracy/__main__.py" in names  # python -m granular.accuracy, the accuracy target's CLI
        zf.extractall(site)
    code = "import granular, granular.study as s; print(granular.__file__); print(s.default_study().name)"
    proc = subprocess.run(
        [sys.executable, "-c", code],
        capture_output=True,
        text=True,
        cwd=tmp_path,
        env={"PYTHONPATH": str(site), "PATH": "/usr/bin:/bin"},
        timeout=300,
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    where, name = proc.stdout.split()
    assert Path(where).is_relative_to(site) and name == "default"
