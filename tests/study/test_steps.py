"""The rules' steps (granular.steps): a scene in one job and the same scene sharded write the same numbers."""

import pytest


@pytest.fixture(scope="module")
def both(tmp_path_factory, tiny_config, scene_steps):
    out = tmp_path_factory.mktemp("steps")
    cfg = tiny_config(N=32, fidelity="adaptive")
    figures = {"ratio_distribution": str(out / "one" / "ratio_distribution.png")}
    one = scene_steps({**cfg, "shards": 1}, "deposition", out / "one", figures=figures)  # cfg: the unresolved dict
    sharded = scene_steps({**cfg, "shards": 3}, "deposition", out / "sharded")
    return one, sharded, figures


def test_one_job_and_shards_write_identical_variables(both, same_variables):
    one, sharded, _ = both
    assert len(one) == 4 and len(sharded) == 4 + 3  # samples, ensemble, sobol, separation (+ 3 shards)
    pairs = list(zip(one, [sharded[0], *sharded[-3:]], strict=True))
    compared = 0
    for a, b in pairs:
        assert a.name == b.name
        compared += same_variables(a, b)
    assert compared > 50


def test_one_job_draws_the_figures_it_is_given(both):
    _, _, figures = both
    for path in figures.values():
        with open(path, "rb") as f:
            assert f.read(8) == b"\x89PNG\r\n\x1a\n"
