"""The pipeline benchmark (benchmarks/pipeline.py) at a tiny N: it measures every stage and the files it
times are the pipeline's own (the gathered ensemble is the one a single job computes). No timings asserted."""

import numpy as np
import pytest

from benchmarks import pipeline
from granular import io
from granular import study as st


@pytest.fixture(scope="module")
def measured(tmp_path_factory):
    out = tmp_path_factory.mktemp("bench")
    results = pipeline.run([6], scenes=["deposition"], shards=3, fresh=False, keep=out)
    return results, out / "N64" / "deposition"


def test_every_stage_has_a_cpu_time_and_a_peak(measured):
    results, _ = measured
    r = results[64]["deposition"]
    for stage in pipeline.STAGES:
        assert r[stage]["cpu"] > 0 and r[stage]["maxrss_MB"] > 0
    assert len(r["shards"]["per_shard_cpu"]) == 3
    assert 0 < r["kernel_cpu"] <= r["model_cpu"] <= r["shards"]["cpu"]
    assert "sample" not in r  # the shards build the design: no serial job writes it first
    serial = sum(r[s]["cpu"] for s in ("gather", "analyse"))
    assert r["serial_over_shards"] == pytest.approx(serial / r["shards"]["cpu"])
    assert r["serial_over_model"] == pytest.approx(serial / r["model_cpu"])
    assert r["serial_over_model"] >= r["serial_over_shards"]  # the model is part of the shards
    assert r["pipeline_cpu"] == pytest.approx(sum(r[s]["cpu"] for s in pipeline.STAGES) - r["model_cpu"])
    assert "2^6" in pipeline.table(results)


def test_the_gathered_design_is_the_whole_design(measured):
    """The shards' rows of the design, joined by gather, are the design built at once, bit for bit."""
    _, out = measured
    study = pipeline.study_for(64, shards=3, scenes=["deposition"])
    whole = st.sample(study, "deposition")
    gathered = io.read_netcdf(out / "samples.nc")
    assert set(gathered.variables) == set(whole.variables)
    for name in whole.variables:
        a, b = whole[name].values, gathered[name].values
        assert a.dtype == b.dtype and np.array_equal(a, b), name
    assert {k: gathered.attrs[k] for k in whole.attrs} == whole.attrs
    assert gathered.attrs["title"].startswith("granular samples")  # not a shard's title


def test_the_gathered_ensemble_is_the_one_job_ensemble(measured):
    _, out = measured
    study = pipeline.study_for(64, shards=3, scenes=["deposition"])
    samples = io.read_netcdf(out / "samples.nc")
    one = st.gather([st.evaluate(study, "deposition", samples)], samples.sizes["sample"])
    gathered = io.read_netcdf(out / "ensemble.nc")
    assert set(gathered.variables) == set(one.variables)
    for name in one.variables:
        a, b = one[name].values, gathered[name].values
        assert a.dtype == b.dtype and np.array_equal(a, b, equal_nan=a.dtype.kind == "f"), name
