"""``python -m granular.precompile``: build the compiled kernels' on-disk cache once, before any run needs it.

The main-job install runs it, so the first ``snakemake -c2`` does not compile in every parallel job;
the workflow also runs it (:func:`build_missing`, when a cache is missing) before its first job.

This module sits above the model: it warms the kernels (:mod:`granular.kernels`) through the public
API (``timescales``, ``simulate``), which imports them; nothing of the model imports this module.
"""

from __future__ import annotations

import argparse
import subprocess
import sys

from . import kernels
from .model import timescales
from .parameters import Parameters
from .scenes import Scene
from .trajectory import simulate


def build(family: str) -> None:
    """Compile and cache ``family`` (a key of :data:`granular.kernels.FAMILIES`) by one small evaluation
    that reaches every kernel of it."""
    kernels.quiet()  # building is the point here: no notice
    params = Parameters()
    if family == "reduced":
        timescales(Scene.step(28.0, 29.0), params, fidelity="reduced")
    else:
        for scene in (Scene.step(28.0, 29.0), Scene.step(28.0, 27.0)):
            timescales(scene, params, fidelity="full")
    simulate(Scene.step(28.0, 27.0), params, fidelity=family, t_end=50.0, n_out=11)


def build_missing(log=print) -> list[str]:
    """Build every family whose cache is missing, each in its own process (they compile in parallel)."""
    missing = kernels.missing()
    if not missing:
        return []
    log(
        f"granular: compiling the model kernels once ({', '.join(missing)};"
        f" about {max(kernels.COMPILE_SECONDS[f] for f in missing)} s)"
    )
    code = "import sys; from granular import precompile; precompile.build(sys.argv[1])"
    procs = [subprocess.Popen([sys.executable, "-c", code, f]) for f in missing]
    codes = [p.wait() for p in procs]
    if any(codes):
        raise RuntimeError(f"granular.precompile: building {missing} failed (exit codes {codes})")
    return missing


def main(argv=None) -> list[str]:
    argparse.ArgumentParser(prog="python -m granular.precompile", description=__doc__.split("\n\n")[0]).parse_args(argv)
    built = build_missing()
    print(f"granular: kernels {'built: ' + ', '.join(built) if built else 'already cached'}")
    return built


if __name__ == "__main__":
    main()
