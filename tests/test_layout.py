"""The house's layout rules, checked on the source: no module reaches into another module's private names,
and modules and functions stay a size a reader can hold in mind."""

import ast
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "granular"
MODULES = sorted(PACKAGE.rglob("*.py"))
MAX_MODULE_LINES = 600
MAX_FUNCTION_LINES = 100
# The known offenders, each with its size when the limits were set as its ceiling: it may shrink (then
# take it off the list), not grow. Nothing else may pass the limits.
MODULE_EXCEPTIONS = {"granular/_full.py": 624}
FUNCTION_EXCEPTIONS: dict[str, int] = {}


def _module_name(path: Path, package: Path = PACKAGE) -> str:
    rel = path.relative_to(package.parent).with_suffix("")
    parts = list(rel.parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _is_module(dotted: str, package: Path = PACKAGE) -> bool:
    base = package.parent.joinpath(*dotted.split("."))
    return base.with_suffix(".py").exists() or (base / "__init__.py").exists()


def _resolve(path: Path, node: ast.ImportFrom, package: Path = PACKAGE) -> str:
    if not node.level:
        return node.module or ""
    here = _module_name(path, package).split(".")
    if path.name != "__init__.py":
        here = here[:-1]
    base = here[: len(here) - node.level + 1]
    return ".".join(base + ([node.module] if node.module else []))


def _private_uses(path: Path, package: Path = PACKAGE) -> list[str]:
    """The private names of other modules that ``path`` (a module of ``package``) uses, one line each."""
    tree = ast.parse(path.read_text())
    out, aliases = [], {}
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom):
            source = _resolve(path, node, package)
            if not source.startswith("granular"):
                continue
            for alias in node.names:
                full = f"{source}.{alias.name}"
                if _is_module(full, package):
                    aliases[alias.asname or alias.name] = full  # a module: `from . import _full` is fine
                elif alias.name.startswith("_") and not alias.name.startswith("__"):
                    out.append(f"line {node.lineno}: from {source} import {alias.name}")
        elif isinstance(node, ast.Import):
            for alias in node.names:
                if alias.name.startswith("granular"):
                    aliases[alias.asname or alias.name] = alias.name
    for node in ast.walk(tree):
        if (
            isinstance(node, ast.Attribute)
            and isinstance(node.value, ast.Name)
            and node.value.id in aliases
            and node.attr.startswith("_")
            and not node.attr.startswith("__")
            and not _is_module(f"{aliases[node.value.id]}.{node.attr}", package)
        ):
            out.append(f"line {node.lineno}: {node.value.id}.{node.attr}")
    return out


@pytest.mark.parametrize("path", MODULES, ids=lambda p: p.relative_to(PACKAGE.parent).as_posix())
def test_no_module_uses_another_modules_private_names(path):
    """A package may use its private submodules (`_full`, `_reduced`), never another module's `_names`."""
    assert _private_uses(path) == []


def test_the_rule_can_fail(tmp_path):
    """A probe module in a copy of the package's layout under tmp_path (the source tree is not written to)."""
    package = tmp_path / "granular"
    (package / "study").mkdir(parents=True)
    for name in ("__init__.py", "model.py", "study/__init__.py"):
        (package / name).write_text("")
    bad = package / "study" / "_layout_probe.py"
    bad.write_text("from ..model import _something\nfrom .. import model\nx = model._hidden\n")
    assert _private_uses(bad, package) == ["line 1: from granular.model import _something", "line 3: model._hidden"]
    bad.write_text("from .. import model\nx = model.public\n")
    assert _private_uses(bad, package) == []


def _rel(path: Path) -> str:
    return path.relative_to(PACKAGE.parent).as_posix()


def _module_lines(path: Path) -> int:
    return len(path.read_text().splitlines())


@pytest.mark.parametrize("path", MODULES, ids=_rel)
def test_module_size(path):
    """At most MAX_MODULE_LINES, or a listed exception's ceiling."""
    assert _module_lines(path) <= MODULE_EXCEPTIONS.get(_rel(path), MAX_MODULE_LINES)


def _functions(path: Path):
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
            yield node.name, node.end_lineno - node.lineno + 1


@pytest.mark.parametrize("path", MODULES, ids=_rel)
def test_function_size(path):
    """At most MAX_FUNCTION_LINES, or a listed exception's ceiling."""
    limit = lambda name: FUNCTION_EXCEPTIONS.get(f"{_rel(path)}:{name}", MAX_FUNCTION_LINES)  # noqa: E731
    assert [(name, n) for name, n in _functions(path) if n > limit(name)] == []


def test_every_exception_is_still_an_offender():
    """An exception names a module or function that exists and is still over the limit: one that shrank below
    it comes off the list, so the limit then holds for it too."""
    sizes = {_rel(p): _module_lines(p) for p in MODULES}
    assert {m: sizes.get(m) for m in MODULE_EXCEPTIONS if not sizes.get(m, 0) > MAX_MODULE_LINES} == {}
    functions = {f"{_rel(p)}:{name}": n for p in MODULES for name, n in _functions(p)}
    assert {f: functions.get(f) for f in FUNCTION_EXCEPTIONS if not functions.get(f, 0) > MAX_FUNCTION_LINES} == {}
