"""Fast validation and unpacking of the vehicle state for the per-step guidance calls."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from varact._validation import as_finite_array
from varact.plant.dynamics.base import has_float_twin

__all__ = ["PerStepLaw", "unpack_state"]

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


def has_bias_jacobian_rows(dynamics: object) -> bool:
    """Whether ``dynamics`` has the float twin ``bias_jacobian_rows`` of ``bias_jacobian``.

    The plant's rule, as :func:`has_bias_terms`.
    """
    return has_float_twin(dynamics, "bias_jacobian", "bias_jacobian_rows")


def bias_values(dynamics: object, twin: bool, values: tuple[float, ...] | list[float],
                state: np.ndarray) -> tuple[float, ...] | list[float]:
    """The model's bias ``n`` at the state, as three floats.

    Through ``bias_terms`` when ``twin`` (see :func:`has_bias_terms`), else ``bias(state)``;
    ``values`` and ``state`` are the state as six floats and as an array (6,).
    """
    if twin:
        return dynamics.bias_terms(values[3], values[4], values[5])  # type: ignore[attr-defined]
    return np.asarray(dynamics.bias(state), dtype=float).tolist()  # type: ignore[attr-defined]


class PerStepLaw:
    """Base of the laws with a per-step path ``_tasks`` beside their validating ``tasks``.

    The controller calls ``_tasks`` (checked floats). A subclass that overrides ``tasks``
    alone keeps it on that path too: its ``_tasks`` becomes :meth:`_tasks_through_tasks`,
    which calls ``tasks``. A law whose ``_tasks`` has another signature overrides
    :meth:`_tasks_through_tasks` to match.
    """

    def __init_subclass__(cls, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        if "tasks" in vars(cls) and "_tasks" not in vars(cls):
            cls._tasks = cls._tasks_through_tasks  # type: ignore[attr-defined]

    def _tasks_through_tasks(self, t: float, values: tuple[float, ...] | list[float], s: float,
                             A: ArrayLike | None) -> Any:
        """``_tasks`` of a subclass that overrides ``tasks``: its own ``tasks``."""
        return self.tasks(t, np.array(values, dtype=float), s, A)  # type: ignore[attr-defined]
