"""SciPy's scrambled Sobol' sequence in numpy, without importing scipy.stats.

:func:`scrambled_sobol` reproduces ``scipy.stats.qmc.Sobol(d, scramble=True, seed=seed).random(n)``
bit for bit (SciPy's defaults: 30 bits, unsigned 32-bit integers, Joe & Kuo's direction numbers,
linear matrix scramble plus digital shift), for n a power of two. Importing scipy.stats costs
0.8-1.0 s of CPU in every job that builds a design; the points themselves take ~0.01 s.

What SciPy does, step by step (scipy/stats/_qmc.py, class Sobol, and scipy/stats/_sobol.pyx):

* an integer ``seed`` passed as ``seed=`` becomes ``np.random.default_rng(seed)`` (_qmc.py's own
  ``check_random_state``, not scipy._lib's, which would make a RandomState);
* the direction numbers ``v`` (d x bits) come from ``_sobol_direction_numbers.npz`` by Bratley &
  Fox's recurrence, column j scaled by 2^(bits - 1 - j) (:func:`direction_numbers`);
* the scramble draws, in this order, ``integers(0, 2, (d, bits), uint32)`` for the shift (bit b of
  dimension k's shift is draw [k, b]) and ``integers(0, 2, (d, bits, bits), uint32)`` for the lower
  triangular matrices, whose diagonals are then set to 1 (:func:`scramble`);
* point 0 is the shift; point i is the shift XOR the direction numbers of the bits of the Gray code
  of i; a point's float is its integer times 2^-bits (exact in float64) (:func:`points`).

The tests compare against whatever SciPy is installed, so a SciPy that changes any of this fails them.
"""

from __future__ import annotations

import functools
import importlib.util
from pathlib import Path

import numpy as np

BITS = 30  # SciPy's default ``bits``: at most 2^30 points
MAXDIM = 21201  # dimensions of the direction numbers file
_DTYPE = np.uint32  # SciPy's integer type for bits <= 32; the rng draws are made in it


def scrambled_sobol(d: int, n: int, seed: int) -> np.ndarray:
    """``scipy.stats.qmc.Sobol(d=d, scramble=True, seed=seed).random(n)``, bit for bit: (n, d) float64.

    ``n`` must be a power of two (SciPy warns otherwise, and the balance properties are lost).
    """
    if not isinstance(d, int | np.integer) or not 1 <= d <= MAXDIM:
        raise ValueError(f"d = {d!r} must be an integer in 1 <= d <= {MAXDIM}")
    if not isinstance(n, int | np.integer) or not 1 <= n <= 2**BITS or n & (n - 1):
        raise ValueError(f"n = {n!r} must be a power of two in 1 <= n <= 2^{BITS}")
    if not isinstance(seed, int | np.integer) or seed < 0:
        raise ValueError(f"seed = {seed!r} must be a non-negative integer")
    try:
        v = direction_numbers(d)
    except FileNotFoundError:  # a SciPy that moved its private file: its own generator, the same numbers, 1 s slower
        from scipy.stats import qmc

        return qmc.Sobol(d=int(d), scramble=True, seed=int(seed)).random(int(n))
    shift, sv = scramble(v, np.random.default_rng(int(seed)))
    return points(shift, sv, int(n))


def direction_numbers(d: int, bits: int = BITS) -> np.ndarray:
    """The unscrambled direction numbers (d, bits), uint32, as SciPy's ``_initialize_v`` makes them."""
    poly, vinit = _direction_numbers_file()
    v = np.zeros((d, bits), dtype=np.int64)
    v[0] = 1
    for k in range(1, d):
        v[k] = _recurrence(int(poly[k]), [int(x) for x in vinit[k]], bits)
    v <<= bits - 1 - np.arange(bits)  # column j times 2^(bits - 1 - j)
    return (v & 0xFFFFFFFF).astype(_DTYPE)  # uint32 arithmetic wraps; it never needs to here


def _recurrence(p: int, vinit: list[int], bits: int) -> list[int]:
    """One dimension's direction numbers from its primitive polynomial ``p`` (degree m = bit length - 1)
    and its m initial numbers: v_j = v_{j-m} XOR sum over the polynomial's bits of 2^(k+1) v_{j-k-1}."""
    m = p.bit_length() - 1
    v = vinit[:m] + [0] * (bits - m)
    for j in range(m, bits):
        new = v[j - m]
        for k in range(m):
            if (p >> (m - 1 - k)) & 1:
                new ^= v[j - k - 1] << (k + 1)
        v[j] = new
    return v


@functools.cache  # ~8 ms to decompress; a design with R replicates asks R times
def _direction_numbers_file() -> tuple[np.ndarray, np.ndarray]:
    """``poly`` (MAXDIM,) and ``vinit`` (MAXDIM, 18) from SciPy's file, found without importing scipy."""
    spec = importlib.util.find_spec("scipy")
    if spec is None or not spec.submodule_search_locations:
        raise ImportError("scipy is not installed: its Sobol' direction numbers file is needed")
    path = Path(next(iter(spec.submodule_search_locations))) / "stats" / "_sobol_direction_numbers.npz"
    with np.load(path) as f:
        poly, vinit = f["poly"], f["vinit"]
    poly.setflags(write=False)  # shared by every call through the cache
    vinit.setflags(write=False)
    return poly, vinit


def scramble(sv: np.ndarray, rng: np.random.Generator, bits: int = BITS) -> tuple[np.ndarray, np.ndarray]:
    """The digital shift (d,) and the scrambled direction numbers (d, bits), as SciPy's ``_scramble``
    and ``_cscramble``: the shift's draws first, then the matrices'."""
    d = sv.shape[0]
    shift = rng.integers(0, 2, size=(d, bits), dtype=_DTYPE) @ (2 ** np.arange(bits, dtype=_DTYPE))
    ltm = np.tril(rng.integers(0, 2, size=(d, bits, bits), dtype=_DTYPE))
    ltm[:, np.arange(bits), np.arange(bits)] = 1
    # Output bit (bits - 1 - p) of v is the parity of row p of L (entry i as bit bits - 1 - i) AND v.
    v_bits = (sv[:, :, None] >> np.arange(bits - 1, -1, -1, dtype=_DTYPE)) & 1  # (d, j, i)
    parity = np.einsum("dpi,dji->djp", ltm.astype(np.int64), v_bits.astype(np.int64)) & 1
    scrambled = parity.astype(_DTYPE) @ (2 ** np.arange(bits - 1, -1, -1, dtype=_DTYPE))
    return shift, scrambled


def points(shift: np.ndarray, sv: np.ndarray, n: int, bits: int = BITS) -> np.ndarray:
    """The first n (a power of two) points: point i is the shift XOR the direction numbers of the set
    bits of i's Gray code, times 2^-bits. Gray codes 2^b .. 2^(b+1) - 1 are those of 0 .. 2^b - 1 in
    reverse order with bit b set, so each doubling is one XOR of the reversed half."""
    q = np.empty((n, shift.shape[0]), dtype=_DTYPE)
    q[0] = shift
    half = 1
    while half < n:
        np.bitwise_xor(q[half - 1 :: -1], sv[:, half.bit_length() - 1], out=q[half : 2 * half])
        half *= 2
    return q.astype(np.float64) * (1.0 / 2**bits)
