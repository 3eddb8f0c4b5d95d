"""Fast validation and unpacking of the vehicle state for the per-step guidance calls."""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike

from varact._validation import as_finite_array
from varact.plant.dynamics.base import has_float_twin

__all__ = ["unpack_state"]

_FLOAT = np.dtype(np.float64)


def unpack_state(state: ArrayLike) -> tuple[float, float, float, float, float, float]:
    """Return ``(x, y, theta_m, u, v, r)`` as floats, raising a ValueError on bad input."""
    if isinstance(state, np.ndarray) and state.shape == (6,) and state.dtype == _FLOAT:
        values = state.tolist()  # Python floats
        if math.isfinite(sum(values)):
            return tuple(values)  # type: ignore[return-value]
    return tuple(as_finite_array("state", state, (6,)).tolist())  # type: ignore[return-value]


def has_bias_terms(dynamics: object) -> bool:
    """Whether ``dynamics`` has a float twin ``bias_terms(u, v, r)`` of its ``bias(state)``.

    The plant's rule (:func:`varact.plant.dynamics.base.has_float_twin`): only when the class
    that defines ``bias`` defines ``bias_terms`` too.
    """
    return has_float_twin(dynamics, "bias", "bias_terms")


def bias_values(dynamics: object, twin: bool, values: tuple[float, ...] | list[float],
                state: np.ndarray) -> tuple[float, ...] | list[float]:
    """The model's bias ``n`` at the state, as three floats.

    Through ``bias_terms`` when ``twin`` (see :func:`has_bias_terms`), else ``bias(state)``;
    ``values`` and ``state`` are the state as six floats and as an array (6,).
    """
    if twin:
        return dynamics.bias_terms(values[3], values[4], values[5])  # type: ignore[attr-defined]
    return np.asarray(dynamics.bias(state), dtype=float).tolist()  # type: ignore[attr-defined]
