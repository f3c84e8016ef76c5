"""The compiled kernels: a first call that compiles says so in one line and compiles only its own family;
a second process loads the cache silently; the cache check follows numba's own layout."""

import os
import subprocess
import sys

import pytest

from granular import kernels

REDUCED_CALL = (
    "import granular; granular.timescales(granular.Scene.step(28.0, 29.0), granular.Parameters(), fidelity='reduced')"
)


def _run(code, cache_dir):
    env = {**os.environ, "NUMBA_CACHE_DIR": str(cache_dir), "PYTHONWARNINGS": "error"}
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=600)


@pytest.mark.slow
def test_first_reduced_call_announces_once_and_compiles_only_the_reduced_kernels(tmp_path):
    first = _run(REDUCED_CALL, tmp_path)
    assert first.returncode == 0, first.stderr
    lines = [line for line in first.stderr.splitlines() if line.startswith("granular: compiling")]
    assert len(lines) == 1 and "reduced-model kernels" in lines[0]
    cached = {p.name.split("-")[0] for p in tmp_path.rglob("*.nbi")}
    assert "_reduced.reduced_kernel" in cached
    assert not any(name.startswith("_full.") for name in cached)  # the full model was never compiled
    again = _run(REDUCED_CALL, tmp_path)
    assert again.returncode == 0 and "granular: compiling" not in again.stderr
    # the cheap check (file names and times, no numba) agrees with numba's layout
    check = _run(
        "from granular import kernels; print(kernels.is_cached('reduced'), kernels.is_cached('full'))", tmp_path
    )
    assert check.stdout.split() == ["True", "False"]


def test_families_name_real_kernels():
    from granular import _full, _reduced

    modules = {"_reduced": _reduced, "_full": _full}
    for module, entries in kernels.FAMILIES.values():
        for entry in entries:
            assert hasattr(getattr(modules[module], entry), "signatures"), f"{module}.{entry} is not a numba kernel"


def _imports(path):
    """(module imported, whether inside a function) for every import statement of a source file."""
    import ast

    tree = ast.parse(path.read_text())
    local = {id(n) for f in ast.walk(tree) if isinstance(f, ast.FunctionDef) for n in ast.walk(f)}
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            yield from ((a.name, id(node) in local) for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            yield ("." * node.level + (node.module or ""), id(node) in local)


def test_the_warm_up_sits_above_the_kernels():
    """kernels (imported by the model) imports nothing of granular; precompile (the warm-up) imports the model
    at its top, no function-local import; no module of the package imports precompile."""
    from pathlib import Path

    package = Path(kernels.__file__).parent
    assert all(not name.startswith((".", "granular")) for name, _ in _imports(package / "kernels.py"))
    warm_up = list(_imports(package / "precompile.py"))
    assert {".", ".model", ".trajectory"} <= {name for name, _ in warm_up} and not any(local for _, local in warm_up)
    for path in package.rglob("*.py"):
        if path.name != "precompile.py":
            assert "precompile" not in {name.rsplit(".", 1)[-1] for name, _ in _imports(path)}, path


@pytest.mark.slow
def test_precompile_builds_a_family_silently(tmp_path):
    built = _run("from granular import precompile; precompile.build('reduced')", tmp_path)
    assert built.returncode == 0, built.stderr
    assert "granular: compiling" not in built.stderr
    check = _run("from granular import kernels; print(kernels.is_cached('reduced'))", tmp_path)
    assert check.stdout.split() == ["True"]
