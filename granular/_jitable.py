"""The relations of :mod:`granular.closures`, registered with numba (``register_jitable``) so that the
integrators' kernels compile them in. Imported by ``granular._full`` and ``granular._reduced`` before
their kernels, and by nothing else: the relations themselves import without numba."""

from numba.extending import register_jitable

from . import closures

for _relation in closures.RELATIONS:
    register_jitable(_relation)
