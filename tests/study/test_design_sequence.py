"""The design is SALib's Saltelli sample, bit for bit: ``unit_design`` against ``SALib.sample.sobol.sample``
on the unit cube, with and without second-order rows, and a shard's rows against the whole design."""

import numpy as np
import pytest

from granular import study


@pytest.mark.parametrize("second_order", [False, True])
@pytest.mark.parametrize(("D", "N", "seed"), [(3, 64, 0), (7, 1024, 20160524)])
def test_the_unit_design_is_salibs_sample(second_order, D, N, seed):
    from SALib.sample import sobol as salib

    names = [f"x{i}" for i in range(D)]
    problem = {"num_vars": D, "names": names, "bounds": [[0.0, 1.0]] * D}
    theirs = salib.sample(problem, N, calc_second_order=second_order, scramble=True, seed=seed)
    ours = study.unit_design(names, N, second_order=second_order, seed=seed)
    assert ours.shape == theirs.shape and ours.tobytes() == theirs.tobytes()


def test_a_shards_blocks_are_those_rows_of_the_whole_design():
    names = ["a", "b", "c"]
    whole = np.column_stack(list(study.design.unit_columns(names, 256, seed=4, replicates=4)))
    blocks = slice(40, 104)
    part = np.column_stack(list(study.design.unit_columns(names, 256, seed=4, replicates=4, blocks=blocks)))
    step = len(names) + 2
    assert part.tobytes() == whole[40 * step : 104 * step].tobytes()
