"""The standard normal distribution function, without scipy.

The sensor models map standard normal draws to uniform variates (the compass's dynamic
noise, the GPS's quantization) with ``Phi(x) = erfc(-x / sqrt 2) / 2``. Importing
``scipy.special`` for its ``ndtr`` costs about a quarter of a second, more than a whole
drop's arithmetic. Here ``erfc`` is the C library's: through a loop over the elements
built ahead of time (:mod:`agas_common.aot`, ``scripts/setup.sh``), or without that build
through ``math.erfc`` per element (about 0.15 microseconds each) in a process without
numba and a numba ufunc calling the same function once numba is loaded, so the numbers
do not depend on which. ``tests/core/test_sensors_distributions.py`` checks the paths
against each other and against ``scipy.special.ndtr``.
"""

from __future__ import annotations

import math
import sys
from typing import Callable

from agas_common import aot
import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = ['standard_normal_cdf']

_MINUS_SQRT_HALF = -math.sqrt(0.5)

_COMPILED_ERFC: Callable[[NDArray[np.float64]], NDArray[np.float64]] | None = None


def _erfc(value: float) -> float:
    """Return the C library's ``erfc`` of one value (compiled by numba into a ufunc)."""
    return math.erfc(value)


def _erfc_loop(x, out):  # pragma: no cover - compiled
    """Write the C library's ``erfc`` of every element of ``x`` to ``out`` (both 1-D)."""
    for i in range(x.size):
        out[i] = math.erfc(x[i])


ERFC_AOT_SIGNATURE = 'void(f8[:], f8[:])'
"""numba signature of the erfc loop's ahead-of-time build."""

ERFC_AHEAD_OF_TIME = aot.Kernel(_erfc_loop, ERFC_AOT_SIGNATURE)
"""The erfc loop's ahead-of-time build (:mod:`agas_common.aot`)."""


def _compiled_erfc() -> Callable[[NDArray[np.float64]], NDArray[np.float64]]:
    """Return ``erfc`` as a numba ufunc (machine code cached)."""
    global _COMPILED_ERFC
    if _COMPILED_ERFC is None:
        import numba

        _COMPILED_ERFC = numba.vectorize(['float64(float64)'], cache=True)(_erfc)
    return _COMPILED_ERFC


def standard_normal_cdf(x: ArrayLike, compiled: bool | None = None) -> NDArray[np.float64]:
    """Return ``Phi(x)``, the standard normal distribution function, element-wise.

    Args:
        x: Values (any shape).
        compiled: Use compiled code (True: the ahead-of-time loop, or without it the
            numba ufunc) or ``math.erfc`` per element (False); None: the ahead-of-time
            loop if it is built, else the ufunc once numba is loaded.

    Returns:
        ``Phi(x)`` in [0, 1], of the shape of ``x``.
    """
    scaled = np.asarray(x, dtype=np.float64) * _MINUS_SQRT_HALF
    ahead = ERFC_AHEAD_OF_TIME.compiled()
    if compiled is None:
        compiled = ahead is not None or 'numba' in sys.modules
    if compiled and ahead is not None:
        flat = np.ascontiguousarray(scaled).reshape(-1)
        out = np.empty_like(flat)
        ahead(flat, out)
        values = out.reshape(scaled.shape)
    elif compiled:
        values = np.asarray(_compiled_erfc()(scaled), dtype=np.float64)
    else:
        erfc = math.erfc
        values = np.fromiter((erfc(v) for v in scaled.ravel().tolist()), dtype=np.float64,
                             count=scaled.size).reshape(scaled.shape)
    result: NDArray[np.float64] = 0.5 * values
    return result
