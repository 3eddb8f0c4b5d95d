"""A thruster: where it sits on the body, where it pushes, and its limits."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from varact._validation import as_finite_float, check_nonnegative, check_positive
from varact.errors import ValidationError

__all__ = ["Thruster"]


@dataclass(frozen=True)
class Thruster:
    """A fixed-direction thruster of a planar vehicle.

    Parameters
    ----------
    x, y
        Position of the thrust's point of application in the body frame [m]
        (x forward, y to port, z up: yaw positive counter-clockwise).
    angle
        Direction of the positive thrust in the body frame [rad], from the body x axis.
    f_min, f_max
        Saturation limits of the thrust [N], ``f_min < 0 <= f_max``; they may be asymmetric
        (propellers push harder ahead than astern).
    dead_zone
        Width of the band around zero in which a command produces no thrust [N], ``>= 0``;
        it must be smaller than both ``|f_min|`` and ``f_max``.
    rate_limit
        Largest change of thrust per second [N/s], or ``None`` for no limit.
    name
        Optional label used in tables and figures.

    Notes
    -----
    Its column of the geometric actuation matrix is
    ``[cos a, sin a, x sin a - y cos a]`` (force X, force Y, moment N per newton of thrust).
    """

    x: float
    y: float
    angle: float
    f_min: float
    f_max: float
    dead_zone: float = 0.0
    rate_limit: float | None = None
    name: str | None = None

    def __post_init__(self) -> None:
        label = f"Thruster({self.name})" if self.name else "Thruster"
        for field_name in ("x", "y", "angle", "f_min", "f_max"):
            value = as_finite_float(f"{label}.{field_name}", getattr(self, field_name))
            object.__setattr__(self, field_name, value)
        if not self.f_min < 0:
            raise ValidationError(f"{label}.f_min", "a negative number (reverse thrust limit)",
                                  self.f_min, "Use a small negative value for a mostly "
                                  "forward-only propeller.")
        if not self.f_max >= 0:
            raise ValidationError(f"{label}.f_max", "a number >= 0", self.f_max)
        if not self.f_min < self.f_max:
            raise ValidationError(f"{label}.f_min", f"a number < f_max = {self.f_max:g}",
                                  self.f_min)
        dead_zone = check_nonnegative(f"{label}.dead_zone", self.dead_zone)
        smallest_limit = min(-self.f_min, self.f_max) if self.f_max > 0 else -self.f_min
        if dead_zone > 0 and dead_zone >= smallest_limit:
            raise ValidationError(
                f"{label}.dead_zone",
                f"a number < min(|f_min|, f_max) = {smallest_limit:g}",
                dead_zone,
            )
        object.__setattr__(self, "dead_zone", dead_zone)
        if self.rate_limit is not None:
            object.__setattr__(
                self, "rate_limit", check_positive(f"{label}.rate_limit", self.rate_limit)
            )
        if self.name is not None and not isinstance(self.name, str):
            raise ValidationError(f"{label}.name", "a string or None", self.name)

    @classmethod
    def from_polar(
        cls,
        radius: float,
        bearing: float,
        gamma: float,
        f_min: float,
        f_max: float,
        dead_zone: float = 0.0,
        rate_limit: float | None = None,
        name: str | None = None,
    ) -> Thruster:
        """Build a thruster from the source report's polar form.

        Parameters
        ----------
        radius
            Distance ``L`` from the body origin to the point of application [m], ``>= 0``.
        bearing
            Angle ``beta_i`` of that point from the body x axis [rad].
        gamma
            Angle ``gamma_i`` of the thrust from the radial direction [rad]; the thrust points
            along ``alpha_i = beta_i + gamma_i`` and its moment arm is ``L sin(gamma_i)``.
        f_min, f_max, dead_zone, rate_limit, name
            As for the constructor.
        """
        radius = check_nonnegative("radius", radius)
        bearing = as_finite_float("bearing", bearing)
        gamma = as_finite_float("gamma", gamma)
        return cls(
            x=radius * math.cos(bearing),
            y=radius * math.sin(bearing),
            angle=bearing + gamma,
            f_min=f_min,
            f_max=f_max,
            dead_zone=dead_zone,
            rate_limit=rate_limit,
            name=name,
        )

    @property
    def column(self) -> NDArray[np.float64]:
        """Its column of the geometric actuation matrix ``[X, Y, N]`` per newton [-, -, m]."""
        c, s = math.cos(self.angle), math.sin(self.angle)
        return np.array([c, s, self.x * s - self.y * c])
