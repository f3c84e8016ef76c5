"""xarray in, xarray out: ``Parameters`` fields and ``Scene`` angles given as ``xarray.DataArray`` objects.

Labelled inputs broadcast by dimension name, as xarray broadcasts, so
``Parameters(S=xr.DataArray(S, dims="S"), e=xr.DataArray(e, dims="e"))`` is an ensemble over (S, e),
and :func:`granular.timescales` returns its variables over those dims, with their coordinates.
Unlabelled arrays broadcast by position, as numpy does; the two do not mix in one call (a
DataArray beside a numpy array of more than one value is refused: which of its axes is which dim?).
"""

from __future__ import annotations

import sys
from collections.abc import Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    import xarray as xr


@dataclass(frozen=True)
class Labels:
    """The dims and coordinates of a labelled ensemble (what its results are laid out over)."""

    dims: tuple[str, ...]
    coords: Mapping[str, xr.DataArray]


def broadcast(values: Mapping[str, object], where: str) -> tuple[dict, Labels | None]:
    """``values`` (name -> number, numpy array or DataArray) with every DataArray broadcast against the
    others by dimension name, each a float DataArray over the same dims in the same order; numbers kept.

    Returns (values, labels); labels is None when nothing is labelled (values returned as they are).
    TypeError for a DataArray beside an unlabelled array of more than one value, ValueError for
    DataArrays whose coordinates along a shared dim differ (naming the fields).
    """
    labelled = {k: v for k, v in values.items() if is_labelled(v)}
    if not labelled:
        return dict(values), None
    xr = sys.modules["xarray"]  # a DataArray was given: its library is imported
    mixed = [k for k, v in values.items() if k not in labelled and v is not None and np.size(v) > 1]
    if mixed:
        raise TypeError(
            f"{where}: {', '.join(mixed)} {'is an array' if len(mixed) == 1 else 'are arrays'} without dims beside"
            f" the xarray.DataArray {', '.join(labelled)}: give it as a DataArray too (its dims name its axes),"
            " or give every array as a plain numpy array"
        )
    try:
        aligned = xr.align(*labelled.values(), join="exact")
    except ValueError as err:
        raise ValueError(
            f"{where}: the coordinates of {', '.join(labelled)} differ along a shared dim ({err})"
        ) from None
    arrays = [a.astype(float) for a in xr.broadcast(*aligned)]
    template = arrays[0]
    out = dict(values)
    out.update({k: a.transpose(*template.dims) for k, a in zip(labelled, arrays, strict=True)})
    return out, Labels(tuple(template.dims), dict(template.coords))


def is_labelled(value) -> bool:
    """Whether ``value`` is an ``xarray.DataArray``. Read without importing xarray: a program that made
    a DataArray has imported it, so the model takes numbers and numpy arrays without xarray's import."""
    xr = sys.modules.get("xarray")
    return xr is not None and isinstance(value, xr.DataArray)


def values_of(value):
    """A DataArray's values as a numpy array (anything else as it is)."""
    return value.values if is_labelled(value) else value
