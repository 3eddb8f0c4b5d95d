"""The per-force constants of allocation problems, validated once.

A vehicle's bounds, dead zones, rate limits, control step and force scale do not change from
one control step to the next; :class:`ForceLimits` checks them once so that the problems built
every step (see :class:`~varact.allocation.ProblemBuilder`) do not pay for it again.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from varact._validation import as_finite_array, as_finite_float
from varact.errors import ValidationError

__all__ = ["ForceLimits"]

Array = NDArray[np.float64]


def broadcast(name: str, value: float | ArrayLike, n: int) -> Array:
    """A finite scalar or (n,) array as a fresh (n,) float array."""
    array = as_finite_array(name, value)
    if array.ndim == 0:
        return np.full(n, float(array))
    if array.shape != (n,):
        raise ValidationError(name, f"a scalar or an array of shape ({n},)", f"shape {array.shape}")
    return array.astype(float, copy=True)


def nonnegative(name: str, value: float | ArrayLike | None, n: int, default: float) -> Array:
    """:func:`broadcast` of a value that must be >= 0 (``default`` when None)."""
    if value is None:
        return np.full(n, default)
    array = broadcast(name, value, n)
    if (array < 0).any():
        raise ValidationError(name, "values >= 0", array)
    return array


def positive_dt(dt: float) -> float:
    """The control step [s], > 0."""
    value = as_finite_float("dt", dt)
    if value <= 0:
        raise ValidationError("dt", "a control step > 0 (s)", dt)
    return value


@dataclass(frozen=True, eq=False)
class ForceLimits:
    """Validated bounds, dead zones, rate limits and force scale of ``n`` forces.

    Attributes
    ----------
    lower, upper
        Force bounds [N] (``-inf`` / ``inf`` allowed), ``lower <= upper``.
    dead_zones
        [N], >= 0.
    rate_limits
        [N/s], > 0, ``inf`` where none.
    dt
        Control step [s] (None when no rate limit is finite and none was given).
    force_scale
        Typical force per thruster [N], > 0 (the effort is made dimensionless with it).
    step
        Largest change per control step, ``rate_limits * dt`` [N] (``inf`` where none), or None
        when no rate limit applies.
    """

    lower: Array
    upper: Array
    dead_zones: Array
    rate_limits: Array
    dt: float | None
    force_scale: Array
    step: Array | None

    @property
    def n(self) -> int:
        """Number of forces."""
        return int(self.lower.size)

    @classmethod
    def checked(
        cls,
        n: int,
        lower: ArrayLike,
        upper: ArrayLike,
        dead_zones: ArrayLike | None = None,
        rate_limits: ArrayLike | None = None,
        dt: float | None = None,
        force_scale: ArrayLike | None = None,
    ) -> ForceLimits:
        """Validate the constants of an :class:`~varact.allocation.AllocationProblem`."""
        lower_a = as_finite_array("lower", lower, (n,), allow_inf=True).copy()
        upper_a = as_finite_array("upper", upper, (n,), allow_inf=True).copy()
        bad = lower_a > upper_a
        if bad.any():
            i = int(np.flatnonzero(bad)[0])
            raise ValidationError(
                f"lower[{i}]",
                f"a value <= upper[{i}] = {upper_a[i]:g}",
                float(lower_a[i]),
                "Each force needs lower <= upper.",
            )
        if (lower_a == np.inf).any() or (upper_a == -np.inf).any():
            raise ValidationError("lower/upper", "lower < inf and upper > -inf", (lower_a, upper_a))
        zones = nonnegative("dead_zones", dead_zones, n, 0.0)
        if force_scale is None:
            finite_lo = np.where(np.isfinite(lower_a), np.abs(lower_a), 0.0)
            finite_hi = np.where(np.isfinite(upper_a), np.abs(upper_a), 0.0)
            scale = np.maximum(finite_lo, finite_hi)
            scale[scale <= 0] = 1.0
        else:
            scale = as_finite_array("force_scale", force_scale, (n,)).copy()
            if (scale <= 0).any():
                raise ValidationError("force_scale", "positive values (N)", scale)
        step = None
        if rate_limits is None:
            rates = np.full(n, np.inf)
            step_dt = None if dt is None else positive_dt(dt)
        else:
            rates = as_finite_array("rate_limits", rate_limits, (n,), allow_inf=True).copy()
            if (rates <= 0).any():
                raise ValidationError("rate_limits", "values > 0 (N/s; inf = no limit)", rates)
            finite = np.isfinite(rates)
            if finite.any():
                if dt is None:
                    raise ValidationError(
                        "dt", "the control step (s) because rate_limits are finite", None
                    )
                step_dt = positive_dt(dt)
                step = np.where(finite, rates * step_dt, np.inf)
            else:
                step_dt = None if dt is None else positive_dt(dt)
        for array in (lower_a, upper_a, zones, rates, scale):
            array.setflags(write=False)
        return cls(lower_a, upper_a, zones, rates, step_dt, scale, step)
