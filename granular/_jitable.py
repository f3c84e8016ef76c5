"""The relations of :mod:`granular.closures`, registered with numba (``register_jitable``) so that the
integrators' kernels compile them in. ``granular._full`` and ``granular._reduced`` take the relations
from here (``from ._jitable import closures as cl``), so the registration precedes their kernels; the
relations themselves import without numba."""

from numba.extending import register_jitable

from . import closures

for _relation in closures.RELATIONS:
    register_jitable(_relation)
