"""Plain Python data, as YAML and JSON write it: what the study's config and the files' attributes are
stored as (``granular.io`` writes them, ``granular.study.Study.config`` returns them)."""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np


def plain_data(value):
    """Plain Python data of (nested) data, as YAML and JSON write it: mappings as dicts with text keys,
    tuples and lists as lists, numpy scalars and arrays as Python numbers and lists."""
    if isinstance(value, Mapping):
        return {str(k): plain_data(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [plain_data(v) for v in value]
    if isinstance(value, np.ndarray):
        return plain_data(value.tolist())
    if isinstance(value, np.generic):
        return value.item()
    return value
