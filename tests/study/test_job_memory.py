"""The memory check per job: a shard's estimate follows its rows, gather's the whole design's, analyse's
(from the shards' partial results) a bounded number of kept samples, and a study too large for the
machine is refused naming the job and what fits."""

import pytest

from granular import study


def big(**changes):
    return study.default_study().replace(N=2**22, second_order=True, **changes)


def test_a_shards_estimate_falls_with_the_shard_count_and_the_others_do_not():
    one, many = big(shards=2), big(shards=16)
    rows = 2**22 * one.block_size("erosion")
    assert study.design.job_rows(one, "erosion", "shard") == rows // 2
    assert study.design.job_rows(many, "erosion", "shard") == rows // 16
    assert study.job_memory(many, "erosion", "shard") < study.job_memory(one, "erosion", "shard")
    for job in ("gather", "analyse"):
        assert study.job_memory(many, "erosion", job) == study.job_memory(one, "erosion", job)
    m = study.design.JOB_MEMORY["shard"]
    assert study.job_memory(many, "erosion", "shard") == int(m.base + m.per_row * rows // 16)


def test_an_uneven_shard_count_is_estimated_on_its_largest_shard():
    s = study.default_study().replace(N=1024, shards=3)
    largest = max(b.stop - b.start for b in (study.shard_blocks(s, i) for i in range(3)))
    assert study.design.job_rows(s, "erosion", "shard") == largest * s.block_size("erosion")


def test_a_study_whose_one_job_is_too_large_is_told_the_shard_count_that_fits():
    s = big()
    shard = study.job_memory(big(shards=4), "erosion", "shard")
    analyse = study.job_memory(big(shards=4), "erosion", "analyse")
    available = max(shard, analyse, study.job_memory(big(shards=4), "erosion", "gather"))
    assert study.job_memory(big(shards=2), "erosion", "shard") > available  # 2 shards do not fit, 4 do
    with pytest.raises(study.ConfigError, match=r"in its largest job .*raise shards \(shards = 4 fits\)"):
        study.check_memory(s.replace(scenes={"erosion": s.config()["scenes"]["erosion"]}), available)
    study.check_memory(big(shards=4, scenes={"erosion": s.config()["scenes"]["erosion"]}), available)


def test_analyse_from_partial_results_does_not_grow_with_N_and_from_the_ensemble_does():
    small, large = big(shards=16).replace(N=2**16), big(shards=16)
    assert study.job_memory(large, "erosion", "analyse") == study.job_memory(small, "erosion", "analyse")
    assert study.job_memory(large, "erosion", "analyse") < study.job_memory(large, "erosion", "shard")
    boot = {"interval": "bootstrap"}
    grows = study.job_memory(large.replace(sobol=boot), "erosion", "analyse")
    assert grows > 10 * study.job_memory(small.replace(sobol=boot), "erosion", "analyse")


def test_keep_partials_runs_no_gather_where_the_partial_results_reduce():
    assert study.design.scene_jobs(big(shards=4, keep="partials")) == ("shard", "summarise", "analyse")
    boot = big(shards=4, keep="partials", sobol={"interval": "bootstrap"})
    assert study.design.scene_jobs(boot) == ("shard", "summarise", "gather", "analyse")


def test_a_job_that_sharding_cannot_shrink_is_refused_without_the_shard_advice():
    s = big(shards=64)
    need = study.job_memory(s, "erosion", "gather")
    with pytest.raises(study.ConfigError, match=r"each gather job .*lower N \(N = \d+ fits\)") as err:
        study.check_memory(s, need - 1)
    assert "raise shards" not in str(err.value)
    assert "set keep: partials" in str(err.value)  # then no gather job runs
    study.check_memory(s.replace(keep="partials"), need - 1)
