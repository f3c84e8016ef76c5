"""The compiled kernels: whether their on-disk cache is built and a one-line notice when a call must
compile. Building the cache (a warm-up through the public API) is :mod:`granular.precompile`, which
sits above the model: this module is imported by the model (:mod:`.reduced`, :mod:`.full`) and
imports nothing of it.

numba compiles a kernel on its first call and caches the machine code on disk (``cache=True``:
``granular/__pycache__``, or ``NUMBA_CACHE_DIR``); later processes load it in milliseconds. The
first call after an install costs :data:`COMPILE_SECONDS` (reduced and full model; measured on this
project's 2-core machines, quoted by the notice and the README), per process, so parallel jobs that
all start cold each pay it. Each family compiles only when it is
first used: a reduced-fidelity run never compiles the full model.
"""

from __future__ import annotations

import hashlib
import os
import sys
from pathlib import Path

_HERE = Path(__file__).resolve().parent
#: Kernel family -> (source module, entry functions whose cache proves the family is built).
FAMILIES = {
    "reduced": ("_reduced", ("reduced_kernel", "manifold_time")),
    "full": ("_full", ("full_kernel", "integrate", "start_state")),
}
#: First-compile cost of each family in seconds, rounded, for the notice (docs/performance.md).
COMPILE_SECONDS = {"reduced": 15, "full": 25}
_announced: set[str] = set()


def _cache_dir() -> Path:
    env = os.environ.get("NUMBA_CACHE_DIR")
    if env:
        # numba's own layout below NUMBA_CACHE_DIR: <package dir name>_<sha1 of its full path>
        return Path(env) / f"{_HERE.name}_{hashlib.sha1(str(_HERE).encode()).hexdigest()}"
    return _HERE / "__pycache__"


def is_cached(family: str) -> bool:
    """True when the family's kernels have an on-disk cache at least as new as their source.

    Reads file names and times only (no numba import), so the workflow can ask cheaply.
    """
    module, entries = FAMILIES[family]
    source = _HERE / f"{module}.py"
    cache = _cache_dir()
    for entry in entries:
        index = sorted(cache.glob(f"{module}.{entry}-*.nbi")) if cache.is_dir() else []
        if not index or max(p.stat().st_mtime for p in index) < source.stat().st_mtime:
            return False
    return True


def missing() -> list[str]:
    """The families (of :data:`FAMILIES`) without an up-to-date on-disk cache, as cheaply as :func:`is_cached`."""
    return [family for family in FAMILIES if not is_cached(family)]


def announce(family: str) -> None:
    """Say, once per process and in one line on stderr, that a call is about to compile ``family``."""
    if family in _announced:
        return
    _announced.add(family)
    if not is_cached(family):
        print(
            f"granular: compiling the {family}-model kernels (once, about {COMPILE_SECONDS[family]} s;"
            " cached for later runs; python -m granular.precompile builds them ahead)",
            file=sys.stderr,
            flush=True,
        )


def quiet() -> None:
    """No compile notice in this process (for :mod:`granular.precompile`, whose point is to compile)."""
    _announced.update(FAMILIES)
