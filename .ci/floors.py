"""The floors of pyproject.toml: a pip constraints file that pins every dependency to its lower bound.

``python .ci/floors.py [EXTRA ...]`` reads ``[project] dependencies`` and the named optional
dependencies (following ``granular[extra]`` references), and prints ``name==floor`` for each
requirement with a ``>=`` bound, then the caps of :data:`CONTEMPORARIES`. A requirement without a
``>=`` bound is an error: a floor the file does not state cannot be tested. ``python .ci/floors.py --check [EXTRA ...]`` prints each floor beside the
version installed and fails unless they are all equal. Used by ``.ci/floors``.
"""

from __future__ import annotations

import sys
from pathlib import Path

import tomllib

try:
    from packaging.requirements import Requirement
except ImportError:  # a bare venv: pip carries its own copy
    from pip._vendor.packaging.requirements import Requirement

PYPROJECT = Path(__file__).resolve().parents[1] / "pyproject.toml"

#: Dependencies of the floors whose newer releases break or deprecate what the floors call, capped
#: at the releases the floors were made with (pyproject.toml does not name them: they are not ours).
CONTEMPORARIES = {
    # matplotlib < 3.10.7 calls the camelCase names that pyparsing 3.3 deprecates
    "pyparsing": "<3.3",
    # snakemake 9.0's validate() uses RefResolver, which jsonschema 4.18 deprecates
    "jsonschema": "<4.18",
}


def requirements(project: dict, extras: list[str]) -> list[Requirement]:
    """The project's dependencies and those of ``extras``, self-references expanded, in file order."""
    name = project["name"]
    optional = project.get("optional-dependencies", {})
    out, seen, todo = [], set(), [None, *extras]
    while todo:
        extra = todo.pop(0)
        if extra in seen:
            continue
        seen.add(extra)
        for line in project["dependencies"] if extra is None else optional[extra]:
            req = Requirement(line)
            if req.name == name:
                todo.extend(sorted(req.extras))
            else:
                out.append(req)
    return out


def floor(req: Requirement) -> str:
    """The version of ``req``'s ``>=`` bound."""
    bounds = [s.version for s in req.specifier if s.operator == ">="]
    if len(bounds) != 1:
        raise SystemExit(f"pyproject.toml: {req} has no single '>=' lower bound")
    return bounds[0]


def check(pins: dict[str, str]) -> int:
    """Print floor and installed version of each pin; the number that differ."""
    from importlib.metadata import PackageNotFoundError, version

    try:
        from packaging.version import Version
    except ImportError:
        from pip._vendor.packaging.version import Version

    wrong = 0
    for name, want in pins.items():
        try:
            have = version(name)
        except PackageNotFoundError:
            have = "missing"
        ok = have != "missing" and Version(have) == Version(want)
        wrong += not ok
        print(f"{name:45} floor {want:10} installed {have:10} {'' if ok else '<- not the floor'}")
    return wrong


def main(argv: list[str]) -> int:
    checking = "--check" in argv
    extras = [a for a in argv if a != "--check"]
    project = tomllib.loads(PYPROJECT.read_text())["project"]
    pins = {}
    for req in requirements(project, extras):
        pins.setdefault(req.name.lower(), floor(req))
    if checking:
        return 1 if check(pins) else 0
    for name, version in pins.items():
        print(f"{name}=={version}")
    for name, cap in CONTEMPORARIES.items():
        print(f"{name}{cap}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
