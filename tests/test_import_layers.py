"""The package's layers hold and the study package has no circle (``.importlinter``, checked by import-linter).

Each check is shown to fail: on a copy of the package with one import against the layers, and on a
graph with a circle.
"""

import functools
import shutil
import subprocess
import sys
from pathlib import Path

import grimp
import pytest

ROOT = Path(__file__).resolve().parents[1]
LINT = "from importlinter.cli import lint_imports; raise SystemExit(lint_imports(no_cache=True))"


def lint_imports(root: Path) -> subprocess.CompletedProcess:
    """import-linter's contracts (``root``/.importlinter) on the package under ``root``."""
    env = {"PYTHONPATH": str(root), "PATH": "/usr/bin:/bin"}
    return subprocess.run([sys.executable, "-c", LINT], cwd=root, env=env, capture_output=True, text=True)


def circles(graph: grimp.ImportGraph, package: str) -> list[str]:
    """The modules of ``package`` that import themselves back through other modules of it."""
    modules = {m for m in graph.modules if m.startswith(f"{package}.")}

    @functools.cache
    def reached(module: str) -> frozenset[str]:
        seen, todo = set(), [module]
        while todo:
            for m in graph.find_modules_directly_imported_by(todo.pop()) & modules:
                if m not in seen:
                    seen.add(m)
                    todo.append(m)
        return frozenset(seen)

    return sorted(m for m in modules if m in reached(m))


def test_the_import_contracts_hold():
    result = lint_imports(ROOT)
    assert result.returncode == 0, result.stdout + result.stderr
    assert "0 broken" in result.stdout


def test_the_study_package_has_no_circle():
    # function-local imports count (they hid the circle before); TYPE_CHECKING imports do not run
    graph = grimp.build_graph("granular", exclude_type_checking_imports=True, cache_dir=None)
    assert circles(graph, "granular.study") == []


def test_the_circle_check_finds_a_circle():
    graph = grimp.ImportGraph()
    for importer, imported in [("p.a", "p.b"), ("p.b", "p.c"), ("p.c", "p.a"), ("p.c", "p.d")]:
        graph.add_import(importer=importer, imported=imported)
    assert circles(graph, "p") == ["p.a", "p.b", "p.c"]


@pytest.mark.parametrize(
    "module, line, broken",
    [
        (
            "study/records.py",
            "from . import spec",
            "granular.study.records is not allowed to import granular.study.spec",
        ),
        ("model.py", "from . import study", "granular.model is not allowed to import granular.study"),
        (
            "study/design.py",
            "from ..pipeline import steps",
            "granular.study is not allowed to import granular.pipeline",
        ),
    ],
)
def test_an_import_against_the_layers_breaks_a_contract(tmp_path, module, line, broken):
    shutil.copytree(ROOT / "granular", tmp_path / "granular", ignore=shutil.ignore_patterns("__pycache__"))
    shutil.copy(ROOT / ".importlinter", tmp_path)
    path = tmp_path / "granular" / module
    path.write_text(path.read_text() + f"\n{line}  # against the layers\n")
    result = lint_imports(tmp_path)
    assert result.returncode == 1, result.stdout + result.stderr
    assert broken in " ".join(result.stdout.split())


def contract_layers(text: str, container: str) -> set[str]:
    """The modules the layers contract of ``container`` names (``.importlinter``'s text)."""
    import configparser

    cfg = configparser.ConfigParser()
    cfg.read_string(text)
    for section in cfg.sections():
        if cfg[section].get("containers", "").strip() == container:
            return {
                m.strip()
                for line in cfg[section]["layers"].split("\n")
                for m in line.replace(":", "|").split("|")
                if m.strip()
            }
    return set()


@pytest.mark.parametrize("container", ["granular.study", "granular.pipeline"])
def test_every_module_of_a_contracted_package_is_in_a_layer(container):
    """A module the contract does not name is not held to the layers: a new module must be placed."""
    package = ROOT.joinpath(*container.split("."))
    modules = {p.stem for p in package.glob("*.py") if p.stem != "__init__"}
    named = contract_layers((ROOT / ".importlinter").read_text(), container)
    assert named, f"no layers contract for {container}"
    assert modules - named == set(), f"{container}: modules in no layer of .importlinter"
