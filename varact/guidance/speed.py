"""Speed references for the laws: constant by default, or a function of time."""

from __future__ import annotations

from collections.abc import Callable

from varact._validation import as_finite_float, check_positive
from varact.errors import GuidanceError, ValidationError

__all__ = ["SpeedReference", "as_speed_reference"]


class SpeedReference:
    """A strictly positive speed reference ``nu_ref(t)`` [m/s] with two derivatives.

    Parameters
    ----------
    value
        Constant speed [m/s], > 0 (default 1, the seed's value), used when ``function`` is
        None.
    function
        Optional callable ``t -> (nu_ref, nu_ref_dot, nu_ref_ddot)`` [m/s, m/s^2, m/s^3];
        its value must stay > 0 (checked at every call).

    Notes
    -----
    Law C asks ``nu_dot = nu_ref_dot + k_nu (nu_ref - nu)``, so with exact tracking
    ``nu - nu_ref`` decays as ``exp(-k_nu t)``: a positive reference keeps the speed positive
    once it is, and a vehicle starting at rest accelerates. Law C' uses the same reference for
    the speed along its forward axis; its second derivative enters C' through ``beta_dd``.
    """

    __slots__ = ("function", "value")

    def __init__(self, value: float = 1.0,
                 function: Callable[[float], tuple[float, float, float]] | None = None):
        self.value = check_positive("speed", value)
        if function is not None and not callable(function):
            raise ValidationError("function", "a callable t -> (nu, nu_dot, nu_ddot)", function)
        self.function = function

    def __call__(self, t: float) -> tuple[float, float, float]:
        """Return ``(nu_ref, nu_ref_dot, nu_ref_ddot)`` at time ``t`` [s]."""
        if self.function is None:
            return self.value, 0.0, 0.0
        value, rate, accel = self.function(t)
        value = as_finite_float("speed reference", value)
        if value <= 0.0:
            raise GuidanceError(f"the speed reference must stay > 0 m/s; it is {value:g} at "
                                f"t = {t:g} s (path following needs a positive speed)")
        return value, as_finite_float("speed rate", rate), as_finite_float("speed accel", accel)

    def __repr__(self) -> str:
        if self.function is None:
            return f"SpeedReference({self.value:g})"
        return f"SpeedReference(function={self.function!r})"


def as_speed_reference(speed: float | SpeedReference) -> SpeedReference:
    """Accept a number [m/s] or a :class:`SpeedReference`."""
    if isinstance(speed, SpeedReference):
        return speed
    return SpeedReference(speed)
