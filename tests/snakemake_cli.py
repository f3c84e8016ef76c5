"""Snakemake's command line for the tests: ``snakemake.cli.main``, the function ``python -m snakemake``
calls, run in a fresh fork of a process that has imported Snakemake once (multiprocessing's forkserver).

Each command starts from the same just-imported state, so nothing passes from one command to the next,
but it does not pay Snakemake's import and plugin discovery again, most of a dry run's CPU
(docs/performance.md, "The whole suite"). Tests of the start itself (the main-job install, a signal, a
kill) run a real process. What differs from a new process: the fork has the pytest worker's
``sys.path`` (the repository's root among it) and the warning options it started with; ``env`` reaches
``os.environ`` and so the jobs Snakemake starts.
"""

from __future__ import annotations

import logging
import multiprocessing
import os
import subprocess
import sys
import tempfile
import traceback
from pathlib import Path

#: The same command line as a process of its own: for the runs a test signals or kills, whose start and
#: end are what it tests.
PROCESS = [sys.executable, "-m", "snakemake"]

_context = None


def _forkserver():
    """This process's forkserver, started on first use with Snakemake imported (see snakemake_warm)."""
    global _context
    if _context is None:
        _context = multiprocessing.get_context("forkserver")
        _context.set_forkserver_preload(["tests.snakemake_warm"])
    return _context


def _main(args: list[str], cwd: str, env: dict, out: str, err: str) -> None:
    """In the fork: the command's directory, environment and output files, then Snakemake's main."""
    os.chdir(cwd)
    os.environ.clear()
    os.environ.update(env)
    for fd, path in ((1, out), (2, err)):
        os.dup2(os.open(path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC), fd)
    sys.argv = ["snakemake", *args]
    import snakemake.cli

    code = 1
    try:
        snakemake.cli.main(args)
    except SystemExit as end:  # as the interpreter ends on it: None is 0, other than a number is printed
        code = 0 if end.code is None else end.code if isinstance(end.code, int) else 1
        if not isinstance(end.code, int | None):
            print(end.code, file=sys.stderr)
    except BaseException:  # noqa: BLE001 - as the interpreter reports it, then exit 1
        traceback.print_exc()
    finally:
        logging.shutdown()  # what a process's exit does: the log handlers write what they hold
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(code)


def run(args: list[str], *, cwd=None, env: dict | None = None, timeout: float = 600) -> subprocess.CompletedProcess:
    """``snakemake *args`` in ``cwd`` with ``env`` (default: this process's); its exit code and output
    as :func:`subprocess.run` with ``capture_output=True, text=True`` gives them."""
    with tempfile.TemporaryDirectory(prefix="snakemake-cli-") as tmp:
        out, err = str(Path(tmp) / "out"), str(Path(tmp) / "err")
        where = str(cwd or os.getcwd())
        proc = _forkserver().Process(target=_main, args=(list(args), where, dict(env or os.environ), out, err))
        proc.start()
        try:
            proc.join(timeout)
            timed_out = proc.is_alive()
        finally:  # a timeout, or the test interrupted: the command does not run on (as subprocess.run)
            if proc.is_alive():
                proc.kill()
                proc.join()
        read = [Path(p).read_text(errors="replace") if Path(p).exists() else "" for p in (out, err)]
    if timed_out:
        raise subprocess.TimeoutExpired(["snakemake", *args], timeout, output=read[0], stderr=read[1])
    return subprocess.CompletedProcess(["snakemake", *args], proc.exitcode, *read)
