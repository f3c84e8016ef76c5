"""An arrest box that crosses atan(alpha), dropped (issue 16): the API refuses a call whose every sample
breaks its scene kind's regime, but the study evaluates subsets of a design (the adaptive audit's
rows may all keep flowing), so it asks for status codes instead and drops those blocks."""

import numpy as np
import pytest

from granular import Scene, study, timescales


def test_an_arrest_box_crossing_alpha_runs_adaptive_when_dropping(tiny_config):
    scene = {"kind": "arrest", "phi0": 28.0, "phi1": {"distribution": "uniform", "lower": 20.0, "upper": 23.0}}
    cfg = study.resolve_config(tiny_config(invalid_samples="drop", fidelity="adaptive", scenes={"stop": scene}))
    samples = study.sample(cfg, "stop")
    ens = study.evaluate(cfg, "stop", samples)
    status = ens["status"].values
    assert 10 in status and 1 in status
    assert np.all(np.isnan(ens["t_arrest"].values[status == 10]))
    assert np.all(np.isfinite(ens["t_arrest"].values[status == 1]))


def test_the_api_refuses_the_same_scene_unless_asked_for_status():
    with pytest.raises(ValueError, match="does not arrest"):
        timescales(Scene.arrest(28.0, 25.0))
    ds = timescales(Scene.arrest(28.0, 25.0), refuse_broken_regime=False)
    assert int(ds["status"]) == 10 and not bool(ds["valid"]) and np.isnan(float(ds["t_arrest"]))
