"""The rules' steps (granular.pipeline.steps): a scene in one job and the same scene sharded write the same numbers."""

from pathlib import Path

import pytest


@pytest.fixture(scope="module")
def both(tmp_path_factory, tiny_config, scene_steps):
    out = tmp_path_factory.mktemp("steps")
    cfg = tiny_config(N=32, fidelity="adaptive")
    figures = {"ratio_distribution": str(out / "one" / "ratio_distribution.png")}
    one = scene_steps({**cfg, "shards": 1}, "deposition", out / "one", figures=figures)  # cfg: the unresolved dict
    sharded = scene_steps({**cfg, "shards": 3}, "deposition", out / "sharded")
    return one, sharded, figures


def test_one_job_and_shards_write_identical_variables(both, same_variables, close_variables):
    """The same numbers, sobol.nc's floats and the failure indicator's indices to round-off: sharded, they
    come from the shards' partial sums."""
    one, sharded, _ = both
    # samples, ensemble, sobol, separation (+ 3 shards' rows of the design, 3 of the model's, 3 partial
    # sums, 3 separation summaries)
    assert len(one) == 4 and len(sharded) == 4 + 3 + 3 + 3 + 3
    pairs = list(zip(one, [sharded[0], *sharded[-3:]], strict=True))
    compared = 0
    for a, b in pairs:
        assert a.name == b.name
        if a.name == "sobol.nc":
            compared += close_variables(a, b)
        elif a.name == "separation.nc":
            compared += close_variables(a, b, close=lambda name: name.startswith("failure_"))
        else:
            compared += same_variables(a, b)
    assert compared > 50


def test_a_shard_is_cf_clean(both, cf_check):
    """The file types the other CF tests do not write: a shard's rows of the design and its evaluation
    (the compliance-checker too)."""
    _, sharded, _ = both
    assert [sharded[i].parent.name for i in (1, 4, 7, 10)] == ["design", "shards", "partials", "separation_partials"]
    for i in (1, 4, 7, 10):
        cf_check(sharded[i])


def test_one_job_draws_the_figures_it_is_given(both, drawn_png):
    """The figure named (and no other) as a decodable PNG of the figure's size at io.write_figure's dpi, not blank."""
    import inspect

    from granular import io, plotting

    one, _, figures = both
    assert sorted(p.name for p in Path(figures["ratio_distribution"]).parent.glob("*.png")) == [
        "ratio_distribution.png"
    ]
    dpi = inspect.signature(io.write_figure).parameters["dpi"].default
    width, height = plotting.ratio_distribution(io.read_netcdf(one[-1])).get_size_inches() * dpi  # separation.nc
    drawn_png(figures["ratio_distribution"], size=(round(width), round(height)))


@pytest.mark.parametrize(
    ("parts", "ok"),
    [
        ([range(0, 5), range(5, 9)], True),
        ([range(0, 5)], False),  # a shard missing
        ([range(5, 9), range(0, 5)], False),  # out of order
        ([range(0, 5), range(4, 9)], False),  # overlapping
        ([range(0, 5), range(5, 10)], False),  # more rows than the design
    ],
)
def test_gather_refuses_shards_that_do_not_cover_the_design_once_in_order(parts, ok):
    import numpy as np
    import xarray as xr

    from granular import study as st

    shards = [xr.Dataset(coords={"sample": np.array(list(r))}) for r in parts]
    if ok:
        st.check_cover(shards, 9)
    else:
        with pytest.raises(ValueError, match="not 0..8 exactly once in order"):
            st.check_cover(shards, 9)
