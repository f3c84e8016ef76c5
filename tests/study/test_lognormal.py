"""The lognormal distribution of a study parameter, and the hints for distribution names the study lacks."""

import copy
import math
from pathlib import Path

import numpy as np
import pytest
import yaml
from snakemake.exceptions import WorkflowError
from snakemake.utils import validate

from granular import study
from granular.study import design

ROOT = Path(__file__).resolve().parents[2]
SCHEMA = str(ROOT / "workflow" / "schemas" / "config.schema.json")
S_LOGNORMAL = {"distribution": "lognormal", "median": 1.0e9, "sigma": 1.2, "lower": 1.0e7, "upper": 1.0e11}


@pytest.fixture
def default():
    with open(ROOT / "config" / "config.yaml") as f:
        return yaml.safe_load(f)


def _truncated_lognormal_cdf(x, median, sigma, lower, upper):
    """Written from the definition with math.erf, independently of the scipy.stats call the design makes."""
    phi = np.vectorize(lambda z: 0.5 * (1.0 + math.erf(z / math.sqrt(2.0))))
    z = lambda v: (np.log(v) - math.log(median)) / sigma  # noqa: E731
    return (phi(z(x)) - phi(z(lower))) / (phi(z(upper)) - phi(z(lower)))


@pytest.mark.parametrize(
    "box",
    [
        {},  # bounds at -3.8 and +3.8 sigma: barely truncated
        {"lower": 2.0e8, "upper": 3.0e9},  # -1.3 and +0.9 sigma: truncation shapes the whole sample
    ],
)
def test_lognormal_samples_follow_the_truncated_lognormal(default, box):
    spec = {**S_LOGNORMAL, **box}
    default["parameters"]["S"] = spec
    samples = design.sample(study.resolve_config(default), "erosion")
    s = np.sort(samples["S"].values)
    assert s.min() >= spec["lower"] and s.max() <= spec["upper"]
    ecdf = np.arange(1, s.size + 1) / s.size
    ks = np.max(np.abs(ecdf - _truncated_lognormal_cdf(s, *(spec[k] for k in ("median", "sigma", "lower", "upper")))))
    # Saltelli rows repeat the base points, so the sample is not i.i.d.; QMC points still track the CDF closely
    assert ks < 0.02, ks
    if not box:
        assert abs(math.log(np.median(s) / spec["median"])) < 0.05


def test_a_lognormal_study_passes_the_schema_and_is_drawn_on_a_log_axis(default):
    default["parameters"]["S"] = dict(S_LOGNORMAL)
    validate(copy.deepcopy(default), SCHEMA)
    samples = design.sample(study.resolve_config(default), "erosion")
    assert samples["S"].attrs["distribution"].startswith("lognormal, ")


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"sigma": 0.0}, r"parameters.S.sigma = 0.0 must be > 0"),
        ({"median": -1.0}, r"parameters.S.median = -1.0 must be > 0"),
        ({"lower": 0.0}, r"parameters.S.lower = 0.0 must be > 0 for a lognormal"),
        ({"median": None}, r"missing key parameters.S.'median'"),
    ],
)
def test_bad_lognormal_is_refused_naming_the_key(default, change, message):
    spec = {**S_LOGNORMAL, **change}
    default["parameters"]["S"] = {k: v for k, v in spec.items() if v is not None}
    with pytest.raises(study.ConfigError, match=message):
        study.resolve_config(default)


@pytest.mark.parametrize("change", [{"sigma": 0.0}, {"median": -1.0}, {"median": None}])
def test_the_schema_refuses_the_same_lognormals(default, change):
    spec = {**S_LOGNORMAL, **change}
    default["parameters"]["S"] = {k: v for k, v in spec.items() if v is not None}
    with pytest.raises(WorkflowError):
        validate(default, SCHEMA)


@pytest.mark.parametrize(
    ("where", "written", "hint"),
    [
        ("parameter", "normal", "did you mean truncnormal"),
        ("parameter", "Gaussian", "did you mean truncnormal"),
        ("parameter", "log-normal", "did you mean lognormal"),
        ("parameter", "unifrom", "did you mean uniform"),
        ("angle", "normal", "did you mean truncnormal"),
        ("angle", "lognormal", None),  # not offered for angles, and not suggested either
    ],
)
def test_an_unknown_distribution_gets_a_hint(default, where, written, hint):
    if where == "parameter":
        default["parameters"]["e"]["distribution"] = written
        key = "parameters.e.distribution"
    else:
        default["scenes"]["ease"]["phi1"]["distribution"] = written
        key = "scenes.ease.phi1.distribution"
    with pytest.raises(study.ConfigError) as err:
        study.resolve_config(default)
    text = str(err.value)
    assert key in text and repr(written) in text
    if hint is None:
        assert "did you mean" not in text
    else:
        assert hint in text
