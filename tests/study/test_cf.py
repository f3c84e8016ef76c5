"""Every file the study writes is CF-1.10 clean: units a UDUNITS parser accepts and that are nondimensional
('d' would be a day), the scale in its own attribute, no _FillValue on coordinates, the global attributes;
and the IOOS compliance-checker (cf:1.10) finds no failure and no internal error in it (``cf_check`` runs both;
the paper's and the accuracy files go through it in tests/paper and tests/accuracy)."""

import cf_units
import pytest
from conftest import compliance_problems

from granular import io

SCENES = {
    "steepen": {"kind": "step", "phi0": 28.0, "phi1": 29.0},
    "ease": {"kind": "step", "phi0": 28.0, "phi1": 27.0},
    "start": {"kind": "from_rest", "phi1": 28.85},
    "stop": {"kind": "arrest", "phi0": 28.0, "phi1": 21.0},
}


@pytest.fixture(scope="module")
def files(tmp_path_factory, tiny_config, scene_steps):
    cfg = tiny_config(
        N=16,
        shards=1,
        second_order=True,
        wave_speed=["isothermal", "isentropic"],
        scenes=SCENES,
        parameters={"alpha": {"distribution": "uniform", "lower": 0.385, "upper": 0.42}},
    )
    out = tmp_path_factory.mktemp("cf")
    paths = []
    for scene in SCENES:
        paths += scene_steps(cfg, scene, out / scene)
    return paths


def test_every_study_file_is_cf_clean(files, cf_check):
    for path in files:
        cf_check(path)


def test_the_compliance_checker_exit_status_is_0_on_a_label_file(files, tmp_path):
    """What ``compliance-checker --test cf:1.10 -c strict`` runs and exits with (``cchecker.main``: 2 if a check
    raised, else 0 if every check at every priority passed, else 1), in process, on a file with four label
    dimensions (output, parameter, parameter_2, wave_speed). ``cf_check`` counts the same on every file."""
    from compliance_checker.runner import ComplianceChecker

    (sobol,) = [p for p in files if p.parent.name == "ease" and p.name == "sobol.nc"]
    report = tmp_path / "report.txt"
    passed, errors = ComplianceChecker.run_checker(str(sobol), ["cf:1.10"], 0, "strict", output_filename=str(report))
    exit_status = 2 if errors else 0 if passed else 1
    assert exit_status == 0, f"{report.read_text()}\nchecks that raised: {sorted(errors)}"


def test_the_compliance_check_fails_on_string_coordinate_variables(tmp_path):
    """The old layout, labels as a string coordinate variable parameter(parameter) (here written by plain
    xarray, as io did before), makes the checker fail (its monotonicity check raises); the CF layout passes."""
    import numpy as np
    import xarray as xr

    ds = xr.Dataset(
        {"ST": ("parameter", np.ones(2), {"units": "1", "long_name": "total index"})},
        coords={"parameter": ("parameter", ["S", "e"], {"long_name": "input"})},
        attrs=io.cf_global_attrs({}, tmp_path / "old.nc"),
    )
    ds.to_netcdf(tmp_path / "old.nc")
    assert any("internal error in check_coordinate_variables_strict_monotonicity" in p
               for p in compliance_problems(tmp_path / "old.nc"))  # fmt: skip
    assert compliance_problems(io.write_netcdf(ds, tmp_path / "new.nc")) == []


def test_the_checker_catches_what_cf_tools_reject(tmp_path, cf_check):
    """The check can fail: a depth in 'd' (a day to UDUNITS), an unparsable time unit, prose units."""
    import numpy as np
    import xarray as xr

    for bad in ("d", "(d/g)^(1/2)", "output units", "m", "rho_s g d"):
        ds = xr.Dataset({"H": ("x", np.ones(3), {"units": bad, "long_name": "depth"})})
        path = io.write_netcdf(ds, tmp_path / "bad.nc")
        with pytest.raises(AssertionError, match="H: units"):
            cf_check(path)
    assert cf_units.Unit("d").is_time_reference() is False and cf_units.Unit("d").convert(1, "s") == 86400


def test_scales_are_recorded_beside_the_units(files):
    ens = io.read_netcdf(next(p for p in files if p.name == "ensemble.nc" and p.parent.name == "steepen"))
    samples = io.read_netcdf(next(p for p in files if p.name == "samples.nc"))
    assert ens["H0"].attrs["units"] == "1" and ens["H0"].attrs["scale"] == "d"
    assert ens["t_flow"].attrs["scale"] == "(d/g)^(1/2)" and ens["q0"].attrs["scale"] == "d (g d)^(1/2)"
    assert samples["S"].attrs == {**samples["S"].attrs, "units": "1", "scale": "rho_s g d"}
    assert "grain diameters" in ens.attrs["units_convention"]
    assert ens.attrs["references"].endswith("doi:10.1103/PhysRevE.94.052904")
