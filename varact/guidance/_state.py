"""Fast validation and unpacking of the vehicle state for the per-step guidance calls."""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike

from varact._validation import as_finite_array

__all__ = ["unpack_state"]

_FLOAT = np.dtype(np.float64)


def unpack_state(state: ArrayLike) -> tuple[float, float, float, float, float, float]:
    """Return ``(x, y, theta_m, u, v, r)`` as floats, raising a ValueError on bad input."""
    if isinstance(state, np.ndarray) and state.shape == (6,) and state.dtype == _FLOAT:
        values = state.tolist()  # Python floats
        if math.isfinite(sum(values)):
            return tuple(values)  # type: ignore[return-value]
    return tuple(as_finite_array("state", state, (6,)).tolist())  # type: ignore[return-value]
