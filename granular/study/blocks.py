"""The Saltelli block layout, in a module that imports nothing of the study package.

A block is one base row of the design: A, AB_1..AB_D, (BA_1..BA_D with second-order indices), B.
"""

from __future__ import annotations

import numpy as np


def rows_per_block(D: int, second_order: bool = False) -> int:
    """Rows of a Saltelli block of ``D`` inputs: D + 2, or 2 D + 2 with second-order indices."""
    return 2 * D + 2 if second_order else D + 2


def block_rows(blocks: np.ndarray, step: int) -> np.ndarray:
    """The design rows of some base rows (whole blocks of ``step`` rows)."""
    return (np.asarray(blocks)[:, None] * step + np.arange(step)[None, :]).ravel()
