"""``keep``: all (default) or partials, checked like every key, and refused where it cannot hold."""

import pytest
from conftest import default_config, merged

from granular import study


def test_keep_is_all_by_default_and_partials_for_a_sharded_study():
    assert study.resolve_config(default_config()).keep == "all"
    assert study.resolve_config(merged(default_config(), {"shards": 2, "keep": "partials"})).keep == "partials"


def test_an_unknown_keep_is_refused_with_the_choices():
    with pytest.raises(study.ConfigError, match=r"keep.*'everything'.*all.*partials"):
        study.resolve_config(merged(default_config(), {"shards": 2, "keep": "everything"}))


@pytest.mark.parametrize(
    ("changes", "why"),
    [
        ({"shards": 1}, r"here shards = 1"),
        ({"shards": 2, "sobol": {"target": {"halfwidth": 0.05}}}, r"here sobol.target.halfwidth = 0.05"),
    ],
)
def test_keep_partials_needs_a_sharded_study_at_a_fixed_N(changes, why):
    with pytest.raises(study.ConfigError, match=rf"keep = 'partials' needs shards >= 2 .*{why}"):
        study.resolve_config(merged(default_config(), {**changes, "keep": "partials"}))
