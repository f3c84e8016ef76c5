"""The Python API checks what the config checks (issue 16): every argument of Scene, Parameters,
timescales and simulate is refused by a TypeError or ValueError naming the argument and the allowed
range (never a deep traceback, a RuntimeWarning or a silent NaN), and a scene kind's regime rule (an
arrest scene must arrest, a start from rest must flow) is the rule of granular.input_rules."""

import re
import warnings

import numpy as np
import pytest

import granular
from granular import Parameters, Scene, flat_ensemble, input_rules

T, V = TypeError, ValueError

# the calls under test, each a function of the one bad argument (the others good)
CALLS = {
    "Scene.step(phi0)": ("phi0", lambda v: Scene.step(v, 29.0)),
    "Scene.step(phi1)": ("phi1", lambda v: Scene.step(28.0, v)),
    "Scene.from_rest(phi1)": ("phi1", lambda v: Scene.from_rest(v)),
    "Scene.arrest(phi0)": ("phi0", lambda v: Scene.arrest(v, 21.0)),
    "Scene.arrest(phi1)": ("phi1", lambda v: Scene.arrest(28.0, v)),
    "Scene(phi1)": ("phi1", lambda v: Scene("step", v, 28.0)),
    "Scene(phi0)": ("phi0", lambda v: Scene("step", 29.0, v)),
    "Scene(kind)": ("kind", lambda v: Scene(v, 29.0, 28.0)),
    "timescales(scene)": ("scene", lambda v: granular.timescales(v)),
    "timescales(params)": ("params", lambda v: granular.timescales(Scene.step(), v)),
    "timescales(wave_speed)": ("wave_speed", lambda v: granular.timescales(Scene.step(28, 27), wave_speed=v)),
    "timescales(fidelity)": ("fidelity", lambda v: granular.timescales(Scene.step(), fidelity=v)),
    "timescales(rtol)": ("rtol", lambda v: granular.timescales(Scene.step(), fidelity="full", rtol=v)),
    "timescales(quadrature_nodes)": (
        "quadrature_nodes",
        lambda v: granular.timescales(Scene.step(), quadrature_nodes=v),
    ),
    "simulate(scene)": ("scene", lambda v: granular.simulate(v)),
    "simulate(params)": ("params", lambda v: granular.simulate(Scene.step(), v)),
    "simulate(fidelity)": ("fidelity", lambda v: granular.simulate(Scene.step(), fidelity=v)),
    "simulate(wave_speed)": ("wave_speed", lambda v: granular.simulate(Scene.step(28, 27), wave_speed=v)),
    "simulate(t_end)": ("t_end", lambda v: granular.simulate(Scene.step(), t_end=v, n_out=3)),
    "simulate(times)": ("times", lambda v: granular.simulate(Scene.step(), times=v)),
    "simulate(n_out)": ("n_out", lambda v: granular.simulate(Scene.step(), t_end=1.0, n_out=v)),
    "simulate(rtol)": ("rtol", lambda v: granular.simulate(Scene.step(), t_end=1.0, n_out=3, rtol=v)),
    "simulate(max_steps)": ("max_steps", lambda v: granular.simulate(Scene.step(), t_end=1.0, n_out=3, max_steps=v)),
}
for _name in Parameters.names():
    CALLS[f"Parameters({_name})"] = (_name, lambda v, _name=_name: Parameters(**{_name: v}))

NOT_A_NUMBER = [(True, T), ("0.5", T), (None, T), (["0.5"], T), (0.5 + 0j, T), (np.array([]), T), ([0.5, "x"], T)]
NOT_FINITE = [(np.nan, V), (np.inf, V), (-np.inf, V)]
ANGLE = [
    *NOT_A_NUMBER,
    (np.array([True]), T),
    *NOT_FINITE,
    (0.0, V),
    (90.0, V),
    (-5.0, V),
    (np.array([21.0, np.nan]), V),
]
NOT_AN_INTEGER = [(True, T), (16.0, T), ("16", T), (None, T), (16 + 0j, T), (np.float64(16.0), T)]

BAD = {
    "Scene.step(phi0)": ANGLE,
    "Scene.step(phi1)": ANGLE,
    "Scene.from_rest(phi1)": ANGLE,
    "Scene.arrest(phi0)": ANGLE,
    "Scene.arrest(phi1)": ANGLE,
    "Scene(phi1)": ANGLE,
    "Scene(phi0)": [(True, T), ("28", T), (np.array([], dtype=float), T), (np.nan, V), (95.0, V)],
    "Scene(kind)": [("stepp", V), (None, V), (1, V), (["step"], V), (np.array("step"), V)],
    "timescales(scene)": [(None, T), ("step", T), ((28.0, 29.0), T), ({"kind": "step"}, T)],
    "timescales(params)": [("paper", T), ({"e": 0.6}, T), (0.6, T), ([Parameters()], T)],
    "timescales(wave_speed)": [("isothermic", V), (None, V), (["isothermal"], V), (np.array("isothermal"), V)],
    "timescales(fidelity)": [("fast", V), (None, V), (2, V), (np.array(["reduced"]), V)],
    "timescales(rtol)": [*NOT_A_NUMBER[:5], (np.array([1e-8]), T), *NOT_FINITE, (0.0, V), (1e-15, V), (0.1, V)],
    "timescales(quadrature_nodes)": [*NOT_AN_INTEGER, (1, V), (1001, V), (-16, V)],
    "simulate(scene)": [(None, T), ("step", T), ({"kind": "step"}, T)],
    "simulate(params)": [("paper", T), ({"e": 0.6}, T), (0.6, T)],
    "simulate(fidelity)": [("fast", V), (None, V), ("closed_form", V)],
    "simulate(wave_speed)": [("isothermic", V), (None, V), (["isentropic"], V)],
    "simulate(t_end)": [*NOT_A_NUMBER[:5], (np.array([300.0]), T), *NOT_FINITE, (0.0, V), (-1.0, V)],
    "simulate(times)": [
        ("0 1 2", T),
        (["0", "1"], T),
        ([True, False], T),
        ([0, 1j], T),
        ([None, 1.0], T),
        ([], V),
        (np.zeros((2, 2)), V),
        (5.0, V),
        ([0.0, np.nan, 2.0], V),
        ([0.0, np.inf], V),
        ([-1.0, 0.0, 1.0], V),
        ([0.0, 2.0, 1.0], V),
    ],
    "simulate(n_out)": [*NOT_AN_INTEGER, (2.5, T), (0, V), (1, V), (-601, V)],
    "simulate(rtol)": [*NOT_A_NUMBER[:5], *NOT_FINITE, (0.0, V), (1e-15, V), (0.1, V)],
    "simulate(max_steps)": [*NOT_AN_INTEGER, (2.5, T), (0, V), (-1, V), (2**64, V)],
}
OUT_OF_RANGE = {  # a value just outside each parameter's range (Parameters._RANGES)
    "e": [0.0, 1.0],
    "alpha": [0.0],
    "nu": [0.0, 0.64],
    "mu_w": [0.0],
    "W": [0.0],
    "Z": [-1.0],
    "S": [0.0],
    "psi": [-0.1, 0.5],
    "c_hat": [0.0],
    "xi": [-0.1, 1.1],
}
for _name, _values in OUT_OF_RANGE.items():
    BAD[f"Parameters({_name})"] = [*NOT_A_NUMBER, *NOT_FINITE, *[(v, V) for v in _values], (np.array([0.5, np.nan]), V)]

TABLE = [pytest.param(call, value, exc, id=f"{call}={value!r}") for call, cases in BAD.items() for value, exc in cases]


def test_the_table_covers_every_argument_of_the_api():
    assert set(BAD) == set(CALLS)
    assert all(len(cases) >= 3 for cases in BAD.values())
    assert {exc for cases in BAD.values() for _, exc in cases} == {TypeError, ValueError}


@pytest.mark.parametrize(("call", "value", "exc"), TABLE)
def test_a_bad_argument_is_refused_naming_it_and_its_range(call, value, exc):
    arg, make = CALLS[call]
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # a RuntimeWarning is a failure, not a refusal
        with pytest.raises(exc) as info:
            make(value)
    msg = str(info.value)
    assert arg in msg, msg
    # the value, or the first bad entry of an array and where it is
    assert repr(value) in msg or re.search(r"(times\[\d+\] = |first at flat index \d+)", msg), msg
    if arg in ("kind", "fidelity", "wave_speed"):
        assert "not one of" in msg or "use 'reduced' or 'full'" in msg, msg
    elif arg in ("scene", "params"):
        assert re.search(rf"{arg} = .* must be (a )?granular\.", msg), msg
    else:
        assert "allowed range" in msg, msg


@pytest.mark.parametrize(
    "call",
    [
        lambda: granular.timescales(Scene.step(np.int64(28), np.float32(29.0)), quadrature_nodes=np.int64(12)),
        lambda: granular.timescales(Scene.step(), fidelity="full", rtol=np.float32(1e-6)),
        lambda: granular.timescales(Scene("step", [29, 30], 28)),  # an integer list of angles is a list of angles
        lambda: granular.timescales(Scene.step(), Parameters(e=np.float32(0.6), Z=5, W=np.array([19, 20]))),
        lambda: granular.simulate(Scene.step(), t_end=np.float32(5), n_out=np.int64(6), max_steps=np.int32(10**6)),
        lambda: granular.simulate(Scene.step(), times=[0, 1, 1, 2], rtol=1e-6),
    ],
)
def test_good_numbers_of_any_numeric_type_are_accepted(call):
    ds = call()
    assert bool(np.all(ds["valid"].values)) if "valid" in ds else np.all(np.isfinite(ds["q"].values))


# --- the regime rules of the scene kinds -------------------------------------------------------------

PAPER_ALPHA = Parameters().alpha  # 0.4: atan(alpha) = 21.8 deg


@pytest.mark.parametrize("fidelity", ["closed_form", "reduced", "full"])
def test_an_arrest_scene_that_cannot_arrest_is_refused(fidelity):
    assert np.tan(np.deg2rad(25.0)) > PAPER_ALPHA
    with pytest.raises(ValueError, match=r"phi1 = 25 deg, tan phi1 = 0\.4663, alpha = 0\.4.*Scene\.step") as info:
        granular.timescales(Scene.arrest(28, 25), fidelity=fidelity)
    assert "does not arrest" in str(info.value)


def test_simulate_refuses_an_arrest_scene_that_cannot_arrest():
    with pytest.raises(ValueError, match=r"simulate: the flow does not arrest.*tan phi1 = 0\.4663.*Scene\.step"):
        granular.simulate(Scene.arrest(28, 25), t_end=10.0, n_out=3)


def test_an_ensemble_where_no_sample_arrests_is_refused():
    with pytest.raises(ValueError, match=r"alpha = 0\.3\.\.0\.35 in all 2 samples"):
        granular.timescales(Scene.arrest(28, 25), Parameters(alpha=np.array([0.3, 0.35])))


@pytest.mark.parametrize("fidelity", ["closed_form", "reduced", "full"])
def test_arrest_samples_that_do_not_arrest_get_their_own_status(fidelity):
    phi1 = np.array([20.0, 21.0, 22.0, 25.0, 21.5])
    ds = granular.timescales(Scene.arrest(28, phi1), fidelity=fidelity)
    breaks = input_rules.does_not_arrest(np.tan(np.deg2rad(phi1)), PAPER_ALPHA)
    assert breaks.tolist() == [False, False, True, True, False]
    code = {v: k for k, v in granular.STATUS.items()}["flow_does_not_arrest_in_an_arrest_scene_tan_phi1_above_alpha"]
    np.testing.assert_array_equal(ds.status.values == code, breaks)
    np.testing.assert_array_equal(ds.valid.values, ~breaks)
    assert np.all(ds.status.values[~breaks] == 1)  # "arrests"
    for name in ds.data_vars:
        if ds[name].dtype.kind == "f":
            assert np.all(np.isnan(ds[name].values[breaks])), name
    if fidelity != "closed_form":
        t_arrest = ds.t_arrest.values[~breaks]
        assert np.all(np.isfinite(t_arrest) & (t_arrest > 0))
        # the good samples are what they are alone: the bad ones do not disturb them
        alone = granular.timescales(Scene.arrest(28, phi1[~breaks]), fidelity=fidelity)
        np.testing.assert_array_equal(alone.t_arrest.values, t_arrest)


def test_the_arrest_rule_is_decided_per_sample_by_alpha():
    alpha = np.array([0.3, 0.40, 0.41, 0.5])  # tan 22 deg = 0.4040
    ds = granular.timescales(Scene.arrest(28, 22), Parameters(alpha=alpha))
    np.testing.assert_array_equal(ds.valid.values, [False, False, True, True])
    assert np.isfinite(ds.t_arrest.values[2:]).all() and np.isnan(ds.t_arrest.values[:2]).all()


def test_an_arrest_scene_at_tan_phi1_equal_to_alpha_arrests():
    alpha = float(np.tan(np.deg2rad(21.0)))
    ds = granular.timescales(Scene.arrest(28, 21), Parameters(alpha=alpha))
    assert not input_rules.does_not_arrest(np.tan(np.deg2rad(21.0)), alpha)
    assert ds.status.item() == 1 and 0 < ds.t_arrest.item() < np.inf


def test_a_start_from_rest_onto_a_slope_that_cannot_flow():
    # was status 1 ("arrests", valid) with RuntimeWarnings from the erosion time's log1p
    with pytest.raises(ValueError, match=r"no flow starts from rest.*phi1 = 20 deg.*alpha = 0\.4"):
        granular.timescales(Scene.from_rest(20.0))
    with pytest.raises(ValueError, match=r"simulate: no flow starts from rest"):
        granular.simulate(Scene.from_rest(20.0), t_end=1.0, n_out=3)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        ds = granular.timescales(Scene.from_rest(np.array([20.0, 25.0])), fidelity="closed_form")
    assert ds.status.values.tolist() == [11, 0] and granular.STATUS[11].startswith("no_flow_from_rest")
    assert np.isnan(ds.t_e.values[0]) and np.isfinite(ds.t_e.values[1])


def test_a_step_that_arrests_stays_valid_where_the_caller_drops_broken_samples():
    ds = granular.timescales(Scene.step(28, np.array([20.0, 25.0])), refuse_broken_regime=False)
    assert ds.status.values.tolist() == [1, 0] and ds.valid.values.all()


def test_the_status_codes_are_the_rules_of_granular_checks():
    rng = np.random.default_rng(16)
    n = 400
    p = Parameters(e=rng.uniform(0.05, 0.95, n), alpha=rng.uniform(0.2, 0.6, n))
    for scene in (
        Scene.step(28.0, rng.uniform(10.0, 27.5, n)),
        Scene.arrest(28.0, rng.uniform(10.0, 27.0, n)),
        Scene.from_rest(rng.uniform(10.0, 40.0, n)),
    ):
        a = flat_ensemble.flatten(p, scene)
        status = flat_ensemble.validity_status(a, scene)
        tan0 = np.tan(np.deg2rad(28.0)) if scene.kind != "from_rest" else p.alpha
        tan1 = np.tan(np.deg2rad(scene.phi1))
        dense1 = input_rules.at_or_above_dense_limit(tan1, p.e)
        np.testing.assert_array_equal(status == 2, dense1)
        if scene.kind == "from_rest":
            np.testing.assert_array_equal(status == 11, input_rules.no_flow_after(tan1, p.alpha) & ~dense1)
            continue
        dense0 = input_rules.at_or_above_dense_limit(tan0, p.e)
        before = input_rules.no_flow_before(tan0, p.alpha)
        np.testing.assert_array_equal(status == 3, dense0 & ~dense1)
        np.testing.assert_array_equal(status == 4, before & ~dense0 & ~dense1)
        rest = ~(dense0 | dense1 | before)
        code = 10 if scene.kind == "arrest" else 0
        np.testing.assert_array_equal(status[rest & (tan1 > p.alpha)], code)
        np.testing.assert_array_equal(status[rest & (tan1 <= p.alpha)], 1)
        assert 0 < rest.sum() < n  # the draw reaches every branch


def test_the_rules_take_numbers_and_arrays():
    assert input_rules.does_not_arrest(0.5, 0.4) and not input_rules.does_not_arrest(0.4, 0.4)
    assert input_rules.no_flow_after(0.4, 0.4) and not input_rules.no_flow_after(0.41, 0.4)
    assert input_rules.no_flow_before(0.3, 0.4) and not input_rules.no_flow_before(0.5, 0.4)
    k = float(granular.closures.dense_limit_slope(0.6))
    assert input_rules.at_or_above_dense_limit(k, 0.6) and not input_rules.at_or_above_dense_limit(0.99 * k, 0.6)
    e = np.linspace(0.1, 0.9, 5)
    np.testing.assert_array_equal(
        input_rules.at_or_above_dense_limit(0.5, e), 0.5 >= granular.closures.dense_limit_slope(e)
    )
