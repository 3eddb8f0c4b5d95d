"""Singular values of the selector's small matrices, without ``numpy.linalg.svd``'s wrapping.

``numpy.linalg.svd`` checks and converts its argument and enters an error-state context
around its LAPACK routine (a generalised ufunc), several microseconds for a 2 x 3 matrix. The
selector's matrices are already finite float64 arrays, so these helpers call the same
generalised ufunc directly: the same routine on the same numbers, so the same results. A
result that is not finite (LAPACK did not converge: NumPy's floating-point error handling
then warns, where ``numpy.linalg.svd`` raises) is computed again by ``numpy.linalg.svd``,
which raises :class:`numpy.linalg.LinAlgError` for it. Without these ufuncs (another NumPy
layout) the helpers are ``numpy.linalg.svd`` itself.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

__all__ = ["reduced_svd", "singular_values"]

try:  # NumPy 2: the ufuncs behind numpy.linalg.svd
    from numpy.linalg import _umath_linalg

    _VALUES = _umath_linalg.svd
    _REDUCED = _umath_linalg.svd_s
except (ImportError, AttributeError):  # pragma: no cover - other NumPy versions
    _VALUES = _REDUCED = None


def singular_values(matrix: NDArray[np.float64]) -> NDArray[np.float64]:
    """``numpy.linalg.svd(matrix, compute_uv=False)`` of a finite float64 matrix."""
    if _VALUES is not None:
        values = _VALUES(matrix, signature="d->d")
        if values.size == 0 or math.isfinite(values[0]):
            return values
    return np.linalg.svd(matrix, compute_uv=False)


def reduced_svd(matrix: NDArray[np.float64]) -> tuple[NDArray[np.float64], ...]:
    """``numpy.linalg.svd(matrix, full_matrices=False)`` of a finite float64 matrix."""
    if _REDUCED is not None:
        left, values, right = _REDUCED(matrix, signature="d->ddd")
        if values.size == 0 or math.isfinite(values[0]):
            return left, values, right
    return tuple(np.linalg.svd(matrix, full_matrices=False))
