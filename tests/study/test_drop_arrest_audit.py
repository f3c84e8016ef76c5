"""Known regression of the API checks (issue 16), kept visible until granular.study handles it.

timescales now raises when every sample of a call breaks its scene kind's regime. With
``invalid_samples: drop`` an arrest scene's phi1 box may cross atan(alpha); the adaptive audit
(granular.study.evaluation.audit_escalates) calls timescales on the audit rows alone, and when every
one of them keeps flowing (tan phi1 > alpha) the study stops with that ValueError instead of giving
those rows status 10 and dropping their blocks. The fix belongs in granular.study (filter the rows
with granular.checks.does_not_arrest first); this test then passes and the xfail must go.
"""

import pytest

from granular import study


@pytest.mark.xfail(raises=ValueError, strict=True, reason="audit_escalates calls timescales on all-violating rows")
def test_an_arrest_box_crossing_alpha_runs_adaptive_when_dropping(tiny_config):
    scene = {"kind": "arrest", "phi0": 28.0, "phi1": {"distribution": "uniform", "lower": 20.0, "upper": 23.0}}
    cfg = study.resolve_config(tiny_config(invalid_samples="drop", fidelity="adaptive", scenes={"stop": scene}))
    samples = study.sample(cfg, "stop")
    try:
        ens = study.evaluate(cfg, "stop", samples)
    except ValueError as err:  # the known failure, and no other ValueError
        assert "the flow does not arrest" in str(err) and "in all 9 samples" in str(err)
        raise
    assert 10 in ens["status"].values and 1 in ens["status"].values
