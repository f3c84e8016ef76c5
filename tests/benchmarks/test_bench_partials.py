"""The partials benchmark (benchmarks/partials.py) at a tiny N: every stage measured in its own process,
and the two Sobol' paths' datasets agree. No timings asserted."""

from benchmarks import partials


def test_every_stage_is_measured_and_the_paths_agree(tmp_path):
    results = partials.run([6], scene="deposition", shards=2, keep=tmp_path)
    r = results[64]
    for stage in partials.STAGES:
        assert r[stage]["cpu"] >= 0 and r[stage]["maxrss_MB"] > 0
    assert max(r["largest_difference"].values()) < 1e-12
    assert "2^6" in partials.table(results)
