"""One check, one answer (issue 27): a step whose flow arrests is refused by the Python API as the study
config refuses it, and the options of timescales and simulate are keyword-only."""

import math

import numpy as np
import pytest

import granular
from granular import Parameters, Scene, input_rules, study
from granular.pipeline import run
from granular.scenes import FIDELITIES

ALPHA = Parameters().alpha
REPOSE = math.degrees(math.atan(ALPHA))
# the paper's angle of repose and slopes either side of it, as a user would pick them
PHI1 = (10.0, 21.0, REPOSE - 1e-6, REPOSE + 1e-6, 22.0, 27.0)
NO_SCENES = dict.fromkeys(("erosion", "deposition", "ease", "steepen"))


def config_refuses(phi1, alpha=None) -> str | None:
    """The study config's refusal of a step 28 -> phi1 (None when it takes it)."""
    given = {"study": "q", "scenes": {**NO_SCENES, "s": {"kind": "step", "phi0": 28.0, "phi1": float(phi1)}}}
    if alpha is not None:
        given["parameters"] = {"alpha": {"distribution": "uniform", "lower": alpha[0], "upper": alpha[1]}}
    try:
        run.load_study(given)
    except study.ConfigError as err:
        return str(err)
    return None


def api_refuses(scene, params=None, fidelity="reduced") -> str | None:
    try:
        granular.timescales(scene, params, fidelity=fidelity)
    except ValueError as err:
        return str(err)
    return None


@pytest.mark.parametrize("phi1", PHI1)
def test_a_step_is_refused_by_the_api_where_the_config_refuses_it(phi1):
    by_config, by_api = config_refuses(phi1), api_refuses(Scene.step(28.0, phi1))
    assert (by_config is None) == (by_api is None) == (math.tan(math.radians(phi1)) > ALPHA), (by_config, by_api)
    if by_api is not None:
        assert "kind: arrest" in by_config and "kind: arrest" in by_api and "Scene.arrest(28, " in by_api


def test_over_a_box_of_alpha_the_answers_agree_too():
    box = (0.36, 0.42)
    alphas = Parameters(alpha=np.linspace(*box, 7))
    for phi1 in (19.0, 20.0, 22.0, 23.0):
        tan1 = math.tan(math.radians(phi1))
        by_config, by_api = config_refuses(phi1, box), api_refuses(Scene.step(28.0, phi1), alphas)
        assert (by_config is None) == (by_api is None) == (tan1 > box[1]), (phi1, by_config, by_api)


@pytest.mark.parametrize("fidelity", FIDELITIES)
def test_the_refusal_names_the_angle_the_range_and_the_kind_to_use(fidelity):
    message = api_refuses(Scene.step(28, 21), fidelity=fidelity)
    assert message is not None, "Scene.step(28, 21) below the angle of repose was evaluated"
    for part in ("phi1 = 21 deg", "tan phi1 = 0.3839", f"alpha = {ALPHA:g}", f"atan(alpha) = {REPOSE:.4g} deg"):
        assert part in message, (part, message)
    assert "Scene.arrest(28, 21)" in message
    with pytest.raises(ValueError, match=r"^simulate: the flow arrests.*Scene\.arrest\(28, 21\)"):
        granular.simulate(Scene.step(28, 21), t_end=1.0, n_out=3)
    # what it points to runs, and gives the arrest the step would have hidden
    ds = granular.timescales(Scene.arrest(28, 21), fidelity=fidelity)
    assert granular.STATUS[int(ds.status)] == "arrests" and bool(ds.valid)


def test_an_array_of_slopes_says_how_many_arrest_and_where():
    phi1 = np.array([25.0, 20.0, 27.0, 21.0, 21.5])
    arrests = input_rules.no_flow_after(np.tan(np.deg2rad(phi1)), ALPHA)
    message = api_refuses(Scene.step(28.0, phi1))
    first = int(np.flatnonzero(arrests)[0])
    assert f"in {arrests.sum()} of {phi1.size} samples (first at flat index {first})" in message, message
    assert f"phi1 = {phi1[arrests].min():g}..{phi1[arrests].max():g} deg" in message
    # a caller that drops broken samples, as the study does under invalid_samples: drop, gets the statuses
    ds = granular.timescales(Scene.step(28.0, phi1), refuse_broken_regime=False)
    np.testing.assert_array_equal(ds.status.values == granular.flag_codes.Status.ARRESTS, arrests)


@pytest.mark.parametrize(
    ("call", "written"),
    [
        (
            lambda: granular.timescales(Scene.step(), None, "isothermal", "full"),
            "wave_speed='isothermal', fidelity='full'",
        ),
        (lambda: granular.timescales(Scene.step(), None, "closed_form"), "fidelity='closed_form'"),
        (
            lambda: granular.simulate(Scene.step(), None, "full", "isentropic"),
            "fidelity='full', wave_speed='isentropic'",
        ),
        (lambda: granular.simulate(Scene.step(), None, "reduced", "isothermal", 30.0), "<option>=30.0"),
    ],
)
def test_options_given_by_position_are_refused_naming_the_call_to_write(call, written):
    with pytest.raises(TypeError, match="every option by keyword") as err:
        call()
    assert written in str(err.value) and "options: fidelity, wave_speed" in str(err.value)


def test_the_same_options_are_keyword_only_in_both():
    import inspect

    for func in (granular.timescales, granular.simulate):
        params = inspect.signature(func).parameters
        assert [n for n, p in params.items() if p.kind is not p.KEYWORD_ONLY] == ["scene", "params"], func
        assert {"fidelity", "wave_speed"} <= set(params)
