"""The scrambled Sobol' sequence in numpy against SciPy's ``qmc.Sobol``, bit for bit.

No SciPy version is pinned: these tests compare against whatever SciPy is installed (checked with
1.17.1), so a SciPy that changes its direction numbers, its rng draws or its scrambling fails them
loudly instead of silently changing the studies' designs.
"""

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from scipy.stats import qmc

import granular
from granular.study import design
from granular.study.sobol_sequence import direction_numbers, points, scrambled_sobol

SEEDS = [0, 1, 12345, 2**31 - 1, *design.replicate_seeds(0, 4), *design.replicate_seeds(20260101, 2)]
SIZES = [1, 2, 64, 2**12, 2**16]


def _same_bits(ours: np.ndarray, scipys: np.ndarray) -> bool:
    return ours.dtype == scipys.dtype and ours.shape == scipys.shape and ours.tobytes() == scipys.tobytes()


@pytest.mark.parametrize("d", [2, 6, 12, 14, 16])
@pytest.mark.parametrize("seed", SEEDS)
def test_equals_scipy_bit_for_bit(d, seed):
    for n in SIZES:
        ours = scrambled_sobol(d, n, seed)
        # seed= as design.unit_columns used it: an int seed becomes np.random.default_rng(seed)
        scipys = qmc.Sobol(d=d, scramble=True, seed=seed).random(n)
        assert _same_bits(ours, scipys), f"d = {d}, seed = {seed}, n = {n}"


def test_unscrambled_direction_numbers_equal_scipys():
    """The direction numbers alone (no scramble: shift 0) in many dimensions, polynomials of high degree."""
    d, n = 1000, 2**10
    ours = points(np.zeros(d, dtype=np.uint32), direction_numbers(d), n)
    assert _same_bits(ours, qmc.Sobol(d=d, scramble=False).random(n))


def test_first_points_are_a_prefix_of_more_points():
    assert _same_bits(scrambled_sobol(5, 8, 3), scrambled_sobol(5, 2**10, 3)[:8])


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"d": 0, "n": 4, "seed": 0}, "d = 0 must be an integer in 1 <= d <= 21201"),
        ({"d": 21202, "n": 4, "seed": 0}, "d = 21202 must be"),
        ({"d": 2, "n": 3, "seed": 0}, "n = 3 must be a power of two"),
        ({"d": 2, "n": 0, "seed": 0}, "n = 0 must be a power of two"),
        ({"d": 2, "n": 2**31, "seed": 0}, r"n = 2147483648 must be a power of two in 1 <= n <= 2\^30"),
        ({"d": 2, "n": 4, "seed": -1}, "seed = -1 must be a non-negative integer"),
        ({"d": 2, "n": 4, "seed": 1.5}, "seed = 1.5 must be a non-negative integer"),
    ],
)
def test_bad_arguments_are_refused_by_name(kwargs, message):
    with pytest.raises(ValueError, match=message):
        scrambled_sobol(**kwargs)


def test_sampling_the_default_study_does_not_import_scipy_stats():
    """A job that builds a design (each scene's, each shard's) is spared scipy.stats' ~0.9 s of CPU."""
    code = (
        "import sys\n"
        "import granular.study as st\n"
        "study = st.default_study()\n"
        "for scene in study.scenes:\n"
        "    st.sample(study, scene)\n"
        "st.sample(study, next(iter(study.scenes)), blocks=st.shard_blocks(study.replace(shards=2), 1))\n"
        "loaded = sorted(m for m in sys.modules if m == 'scipy.stats' or m.startswith('scipy.stats.'))\n"
        "assert not loaded, loaded\n"
    )
    root = Path(granular.__file__).resolve().parents[1]
    done = subprocess.run(
        [sys.executable, "-c", code],
        cwd=root,
        env={**os.environ, "PYTHONPATH": str(root)},
        capture_output=True,
        text=True,
    )
    assert done.returncode == 0, done.stderr


def test_a_scipy_without_the_direction_numbers_file_falls_back_to_its_own_generator(monkeypatch):
    """If SciPy moves its private file, the design comes from qmc.Sobol itself: the same numbers."""
    import warnings

    from scipy.stats import qmc

    from granular.study import sobol_sequence

    def missing():
        raise FileNotFoundError("_sobol_direction_numbers.npz")

    monkeypatch.setattr(sobol_sequence, "_direction_numbers_file", missing)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        got = sobol_sequence.scrambled_sobol(6, 64, 7)
    np.testing.assert_array_equal(got, qmc.Sobol(d=6, scramble=True, seed=7).random(64))
