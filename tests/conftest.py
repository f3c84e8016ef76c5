"""Fixtures shared by the test packages: the repository root, a tiny study and checks of written files.

Tests mirror the package: ``tests/core`` (closures, parameters, scenes, model, full model, simulate),
``tests/study`` (config, design, evaluation, Sobol', separation, io), ``tests/accuracy``,
``tests/paper`` and ``tests/workflow`` (Snakemake end to end).
"""

from __future__ import annotations

import contextlib
import copy
from pathlib import Path

import pytest
import yaml

ROOT = Path(__file__).resolve().parents[1]
SCHEMA = ROOT / "workflow" / "schemas" / "config.schema.json"
DEFAULT_CONFIG = ROOT / "config" / "config.yaml"


def default_config() -> dict:
    """The default study config as written in config/config.yaml (unresolved)."""
    return yaml.safe_load(DEFAULT_CONFIG.read_text())


def merged(base: dict, changes: dict) -> dict:
    """``base`` with ``changes`` merged in one level deep (nested sections updated, not replaced)."""
    cfg = copy.deepcopy(base)
    for key, value in changes.items():
        if isinstance(value, dict) and isinstance(cfg.get(key), dict):
            cfg[key].update(copy.deepcopy(value))
        else:
            cfg[key] = copy.deepcopy(value)
    return cfg


def snakemake_merged(base: dict, study_file: dict) -> dict:
    """``study_file`` merged onto ``base`` the way Snakemake merges ``--configfile``: key by key, at every depth."""
    from snakemake.utils import update_config

    cfg = copy.deepcopy(base)
    update_config(cfg, copy.deepcopy(study_file))
    return cfg


#: The test files that take longest, longest first (seconds of their tests in one run: docs/performance.md,
#: "Tests and CI"). ``--dist loadfile`` runs a file in one worker; these start before the others, so the
#: last file a worker finishes is a short one, not the SLURM test's five minutes.
LONGEST_FIRST = (
    "tests/workflow/test_slurm.py",
    "tests/workflow/test_main_install.py",
    "tests/workflow/test_workflow.py",
    "tests/study/test_sequential.py",
    "tests/workflow/test_sequential_workflow.py",
    "tests/workflow/test_recovery.py",
    "tests/workflow/test_documented_commands.py",
    "tests/study/test_figures.py",
    "tests/core/test_kernels.py",
    "tests/study/test_cf.py",
)


def pytest_configure(config):
    if hasattr(config.option, "loadscopereorder"):  # pytest-xdist: keep our order, not files by test count
        config.option.loadscopereorder = False
    if not hasattr(config, "workerinput") and not (config.option.collectonly or config.option.help):
        # the kernels built once, before pytest-xdist starts its workers: on a fresh checkout each
        # worker, and each Snakemake run's onstart hook, would otherwise compile the same kernels
        import time

        from granular import kernels

        if not kernels.missing():  # file times only, as the Snakefile's onstart asks
            return
        from granular import precompile

        t0 = time.perf_counter()
        if precompile.build_missing(log=KERNEL_LINES.append):
            KERNEL_LINES.append(f"granular: kernels built in {time.perf_counter() - t0:.0f} s, before pytest's clock")


#: What pytest_configure said of the kernels, for the header of the run (its output is captured).
KERNEL_LINES: list[str] = []


def pytest_report_header(config):
    return KERNEL_LINES


def pytest_collection_modifyitems(config, items):
    """The files of :data:`LONGEST_FIRST` first, in its order; the others after them, as collected."""
    rank = {name: i for i, name in enumerate(LONGEST_FIRST)}
    items.sort(key=lambda item: rank.get(item.nodeid.split("::", 1)[0], len(rank)))


@pytest.fixture(scope="session")
def root() -> Path:
    return ROOT


@pytest.fixture(scope="session")
def config_schema() -> str:
    """The study config's JSON schema, the file the workflow validates against (``snakemake.utils.validate``)."""
    return str(SCHEMA)


def run_scene_steps(cfg: dict, scene: str, out: Path, figures: dict | None = None) -> list[Path]:
    """One scene of ``cfg`` into ``out`` through :mod:`granular.pipeline.steps`, as the rules run it: one
    ``scene`` job with one shard, else ``sample``, every ``evaluate_shard``, ``gather`` and ``analyse``.
    Returns the netCDF files written: samples, the shards (if any), ensemble, sobol, separation."""
    from granular import study
    from granular.pipeline import run, steps

    cfg = study.resolve_config(cfg)
    files = steps.SceneFiles(*(str(out / f"{n}.nc") for n in run.SCENE_FILES), figures=figures or {})
    shards = run.run_scene(cfg, scene, files, out, log=lambda line: None)
    return [Path(files.samples), *shards, *(Path(p) for p in (files.ensemble, files.sobol, files.separation))]


@pytest.fixture(scope="session")
def scene_steps():
    """``scene_steps(cfg, scene, out)``: run a scene as the rules do (:func:`run_scene_steps`)."""
    return run_scene_steps


@pytest.fixture(scope="session")
def tiny_config():
    """``tiny_config(**changes)``: the default study at N = 64, 3 shards, 2 replicates (30 bootstrap resamples), unresolved."""

    def make(**changes) -> dict:
        cfg = merged(default_config(), {"N": 64, "shards": 3, "sobol": {"bootstrap": 30, "replicates": 2}})
        return merged(cfg, changes)

    return make


def assert_same_variables(path_a, path_b) -> int:
    """Every variable (data and coordinates) of two netCDF files is the same array, NaN equal to NaN
    in float variables; returns how many were compared."""
    import numpy as np
    import xarray as xr

    with xr.open_dataset(path_a) as a, xr.open_dataset(path_b) as b:
        assert set(a.variables) == set(b.variables), f"{path_a} and {path_b} hold different variables"
        for name in a.variables:
            x, y = a[name].values, b[name].values
            assert np.array_equal(x, y, equal_nan=x.dtype.kind == "f"), f"{Path(path_a).name}: {name} differs"
        return len(a.variables)


def assert_close_variables(path_a, path_b, rtol: float = 1e-12, close=lambda name: True) -> int:
    """As :func:`assert_same_variables`, but float variables equal to ``rtol`` of each variable's largest
    magnitude (the shards' partial sums add in another order than one pass over the rows); those whose
    name ``close`` refuses, exactly."""
    import numpy as np
    import xarray as xr

    with xr.open_dataset(path_a) as a, xr.open_dataset(path_b) as b:
        assert set(a.variables) == set(b.variables), f"{path_a} and {path_b} hold different variables"
        for name in a.variables:
            x, y = a[name].values, b[name].values
            if x.dtype.kind != "f" or not close(name):
                assert np.array_equal(x, y, equal_nan=x.dtype.kind == "f"), f"{Path(path_a).name}: {name} differs"
                continue
            assert np.array_equal(np.isnan(x), np.isnan(y)), f"{Path(path_a).name}: {name} differs in its NaNs"
            scale = np.nanmax(np.abs(x)) if np.isfinite(x).any() else 0.0
            assert np.allclose(x, y, rtol=0, atol=rtol * scale, equal_nan=True), f"{Path(path_a).name}: {name} differs"
        return len(a.variables)


@pytest.fixture(scope="session")
def close_variables():
    """``close_variables(a, b)``: :func:`assert_close_variables`."""
    return assert_close_variables


@pytest.fixture(scope="session")
def same_variables():
    """``same_variables(a, b)``: assert two netCDF files hold the same arrays (:func:`assert_same_variables`)."""
    return assert_same_variables


def assert_drawn_png(path, size: tuple[int, int] | None = None) -> None:
    """``path`` decodes as a PNG (matplotlib.image.imread) of ``size`` = (width, height) pixels if given, with
    something drawn on it: at least 1 % of its pixels differ from the background (its commonest colour),
    in more than 10 colours."""
    import matplotlib.image
    import numpy as np

    img = matplotlib.image.imread(path)  # raises on anything that is not an image
    assert img.ndim == 3 and img.shape[2] in (3, 4), f"{path}: not an RGB(A) image, shape {img.shape}"
    if size is not None:
        assert (img.shape[1], img.shape[0]) == tuple(size), f"{path}: {img.shape[1]} x {img.shape[0]} px, not {size}"
    pixels = np.round(img.reshape(-1, img.shape[2]) * 255).astype(np.uint32)
    packed = np.zeros(len(pixels), dtype=np.uint32)  # a colour as one integer: np.unique on rows sorts far slower
    for channel in pixels.T:
        packed = (packed << 8) | channel
    _, counts = np.unique(packed, return_counts=True)
    drawn = 1.0 - counts.max() / counts.sum()
    assert drawn > 0.01 and len(counts) > 10, f"{path}: blank ({drawn:.2%} drawn, {len(counts)} colours)"


@pytest.fixture(scope="session")
def drawn_png():
    """``drawn_png(path, size=None)``: assert a PNG of that size with something drawn (:func:`assert_drawn_png`)."""
    return assert_drawn_png


def cf_problems(path) -> list[str]:
    """What a CF checker would reject in a netCDF file: units UDUNITS cannot parse or that carry a
    dimension other than CPU seconds and degrees (every model quantity is nondimensional, so a
    parsable 'd' is a day, not a grain diameter),
    prose in units, a _FillValue on a coordinate, missing global attributes."""
    import cf_units
    import netCDF4

    out = []
    with netCDF4.Dataset(path) as nc:
        for key in ("Conventions", "title", "history", "source", "references"):
            if key not in nc.ncattrs():
                out.append(f"global attribute {key} missing")
        if not str(nc.getncattr("Conventions")).startswith("CF-1.10") if "Conventions" in nc.ncattrs() else False:
            out.append("Conventions is not CF-1.10")
        groups = [nc]
        for var in (v for g in groups for v in g.variables.values()):
            attrs = var.ncattrs()
            if var.dtype is str or getattr(var.dtype, "kind", "") in "SU":
                continue  # labels (a string coordinate) carry no units in CF
            if "units" not in attrs:
                out.append(f"{var.name}: no units")
                continue
            u = var.getncattr("units")
            try:
                unit = cf_units.Unit(u)
            except ValueError:
                out.append(f"{var.name}: units {u!r} do not parse (UDUNITS)")
                continue
            # the model's quantities are nondimensional; CPU seconds and slope angles are the only real units
            if not unit.is_dimensionless() and u not in ("s", "degree"):
                out.append(f"{var.name}: units {u!r} parse as a dimensional unit ({unit.definition})")
            if var.name in nc.dimensions and "_FillValue" in attrs:
                out.append(f"{var.name}: coordinate variable with a _FillValue")
    return out


#: The longest long_name (its scale included) a file may hold.
LONG_NAME_MAX = 70
#: What a long_name must not hold (it names a quantity and its scale), each with where that text belongs.
NOT_A_NAME = {
    "a comparison (a rule: valid_min/valid_max, allowed_range or comment)": r"[<>]",
    "a mask (comment or ancillary_variables)": r"\b(NaN|where)\b",
    "an unbounded range (valid_min, allowed_range)": r"\b(inf|finite)\b",
    "an explanation after a colon or semicolon (comment, definition)": r"[:;]",
    "a remark in parentheses, two or more words (comment)": r"\([^()]*\b[A-Za-z]{2,}\b[^()]*\b[A-Za-z]{2,}\b[^()]*\)",
}


def long_name_problems(long_name: str) -> list[str]:
    """Why ``long_name`` is more than a quantity's name and scale (:data:`NOT_A_NAME`, at most
    :data:`LONG_NAME_MAX` characters); empty if it is just that. Formulas and equation numbers are names
    (``t_e / t_flow``, ``Eq. (24)``, ``(d/g)^(1/2)``); ``(0 < S < inf (finite))``, ``(NaN where valid
    is 0)``, ``(0: it did not)`` and ``(scale: ...)`` are not."""
    import re

    out = [f"{why}: {m.group(0)!r}" for why, rx in NOT_A_NAME.items() if (m := re.search(rx, long_name))]
    if len(long_name) > LONG_NAME_MAX:
        out.append(f"{len(long_name)} characters, more than {LONG_NAME_MAX}")
    return out


_COMPLIANCE_SUITE = []

#: Searches of compliance_checker.cf.util over all variables that its checks repeat for every variable
#: (quadratic: 4-6 s of a separation.nc's 7 s, 44 variables). The file does not change while it is
#: checked, so each runs once per file; the results are the checker's own (copies, in case a caller edits one).
_REPEATED_SEARCHES = (
    "get_auxiliary_coordinate_variables",
    "get_axis_variables",
    "get_time_variables",
    "get_cell_boundary_variables",
    "get_bounds_variables",
)


@contextlib.contextmanager
def _cached_variable_searches():
    from unittest import mock

    from compliance_checker.cf import util

    def cached(search):
        results = {}

        def once(nc):
            if id(nc) not in results:
                results[id(nc)] = (nc, search(nc))  # nc kept: its id is not reused while checked
            return list(results[id(nc)][1])

        return once

    with contextlib.ExitStack() as stack:
        for name in _REPEATED_SEARCHES:
            stack.enter_context(mock.patch.object(util, name, cached(getattr(util, name))))
        yield


def compliance_problems(path, checker: str = "cf:1.10") -> list[str]:
    """What the IOOS compliance-checker (``compliance-checker --test cf:1.10``) reports on a file, in process.

    Counted: every check that scores below its full points at any priority, high (CF "must"), medium
    ("should") and low (suggestions), which is what ``-c strict`` fails on; and every exception a check
    raised (the checker's internal errors, for which the command exits with status 2, as it did on string
    ``x(x)`` coordinates). An empty list is the command's exit status 0 under ``-c strict``.
    """
    import warnings

    from compliance_checker.runner import CheckSuite

    with warnings.catch_warnings(), _cached_variable_searches():
        warnings.simplefilter("ignore")  # the checker's own deprecations are not the file's problems
        if not _COMPLIANCE_SUITE:  # loading the checkers' plugins takes ~1 s: once a session
            _COMPLIANCE_SUITE.append(CheckSuite())
            _COMPLIANCE_SUITE[0].load_all_available_checkers()
        suite = _COMPLIANCE_SUITE[0]
        ds = suite.load_dataset(str(path))
        try:
            groups, errors = suite.run_all(ds, [checker])[checker]
        finally:
            ds.close()
    priority = {3: "high", 2: "medium", 1: "low"}
    out = [f"{checker} internal error in {name}: {err[0]}" for name, err in errors.items()]
    for result in groups:
        if result.value[1] and result.value[0] < result.value[1]:
            out.append(f"{checker} {priority[result.weight]}: {result.name}: {'; '.join(result.msgs)}")
    return out


@pytest.fixture(scope="session")
def cf_check():
    """``cf_check(path)``: assert that a netCDF file is CF-1.10 clean (see :func:`cf_problems`) and that the
    IOOS compliance-checker finds no failure and no internal error in it (:func:`compliance_problems`)."""

    def check(path):
        problems = cf_problems(path) + compliance_problems(path)
        assert not problems, f"{path}: " + "; ".join(problems)

    return check
