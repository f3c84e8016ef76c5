"""Every variable names its scale where tools look: a default xarray plot's axis label (from long_name and
units) and ``ncdump -h``; CF units stay "1". Checked on what timescales and simulate return and on every
file of a study; the labels are printed (``pytest -s``) for a reader to look at."""

import numpy as np
import pytest
from xarray.plot.utils import label_from_attrs

import granular
from granular import Parameters, Scene, units


def _labels(ds, where):
    rows = []
    for name, da in ds.variables.items():
        label = label_from_attrs(ds[name]).replace("\n", " ")
        rows.append((where, name, label))
        scale = da.attrs.get("scale")
        if scale is not None:
            assert da.attrs.get("units") == "1", (where, name, da.attrs)
            assert scale in label or not units.is_unit_expression(scale), (where, name, label)
    return rows


def _print(rows):
    width = max(len(f"{w}:{n}") for w, n, _ in rows)
    for where, name, label in rows:
        print(f"{where}:{name}".ljust(width), "|", label)


@pytest.mark.parametrize("fidelity", ["closed_form", "reduced", "full"])
def test_timescales_and_simulate_name_their_scales(fidelity):
    p = Parameters(S=np.array([1e8, 1e9]))
    rows = []
    for scene in (Scene.step(28, 29), Scene.step(28, 27), Scene.from_rest(28.85), Scene.arrest(28, 21)):
        rows += _labels(granular.timescales(scene, p, fidelity=fidelity), f"{scene.kind}/{scene.regime}")
    scaled = [r for r in rows if ", in units of " in r[2]]
    assert {n for _, n, _ in scaled} >= {"t_flow", "q0", "H0", "tau_lin"}
    if fidelity == "full":
        rows += _labels(granular.simulate(Scene.step(28.0, 27.0), fidelity="full", t_end=20, n_out=5), "simulate")
        assert any(n == "time" and "(d/g)^(1/2)" in lab for w, n, lab in rows if w == "simulate")
    _print(rows)


def test_every_file_of_a_study_names_its_scales():
    result = granular.run_study({"study": "labels", "N": 64, "fidelity": "full"}, log=lambda line: None)
    rows = []
    for scene, files in result.scenes.items():
        for kind in ("samples", "ensemble", "sobol", "separation"):
            rows += _labels(getattr(files, kind), f"{scene}/{kind}")
    named = {n for w, n, lab in rows if ", in units of " in lab}
    assert {"t_flow", "t_bed", "H_inf", "A_e"} <= named
    _print(rows)


def test_the_rule_is_idempotent_and_reads_a_description_as_one():
    attrs = {"long_name": "flow depth", "units": "1", "scale": "d"}
    once = units.named_scale(attrs)
    assert once["long_name"] == "flow depth, in units of d" == units.named_scale(once)["long_name"]
    described = {"long_name": "mean", "scale": "that of each output (see ensemble.nc)"}
    assert units.named_scale(described) == described  # a scale in words stays in the scale attribute
    said = {"long_name": "grain shear modulus in rho_s g d", "scale": "rho_s g d"}
    assert units.named_scale(said) == said
    assert units.is_unit_expression("rho_s g d") and units.is_unit_expression("(g d)^(1/2) d^(-1/6)")
