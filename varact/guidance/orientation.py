"""Orientation targets for the optional orientation task of law C (report section 3.2.2).

Each target gives the wanted heading ``theta_d`` [rad] with its first and second time
derivatives, from an :class:`OrientationContext` describing the vehicle's motion and the
path. Law C then asks ``r_dot = theta_d_dd + k1 (theta_d_dot - r) + k0 wrap(theta_d - theta_m)``.
The derivatives use the motion that the (higher-priority) path tasks are asking for, so the
orientation loop anticipates the vehicle's own manoeuvre.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from dataclasses import dataclass

from varact._validation import as_finite_array, as_finite_float, check_positive

__all__ = ["AlongPath", "FacePoint", "FixedHeading", "OrientationContext", "OrientationTarget"]


@dataclass(frozen=True, slots=True)
class OrientationContext:
    """What an orientation target may use (inertial frame, SI units).

    Attributes
    ----------
    t
        Time [s].
    x, y, theta_m, r
        Vehicle position [m], heading [rad] and yaw rate [rad/s].
    x_dot, y_dot
        Inertial velocity [m/s].
    x_ddot, y_ddot
        Inertial acceleration the path tasks ask for [m/s^2].
    theta_c, theta_c_dot, theta_c_ddot
        Path heading at the target and its derivatives [rad, rad/s, rad/s^2].
    """

    t: float
    x: float
    y: float
    theta_m: float
    r: float
    x_dot: float
    y_dot: float
    x_ddot: float
    y_ddot: float
    theta_c: float
    theta_c_dot: float
    theta_c_ddot: float


class OrientationTarget(ABC):
    """A wanted heading with its derivatives."""

    @abstractmethod
    def reference(self, context: OrientationContext) -> tuple[float, float, float]:
        """Return ``(theta_d, theta_d_dot, theta_d_ddot)`` [rad, rad/s, rad/s^2]."""


class FixedHeading(OrientationTarget):
    """Keep a constant heading [rad]."""

    def __init__(self, heading: float):
        self.heading = as_finite_float("heading", heading)

    def reference(self, context: OrientationContext) -> tuple[float, float, float]:
        """Return ``(heading, 0, 0)``."""
        return self.heading, 0.0, 0.0

    def __repr__(self) -> str:
        return f"FixedHeading({self.heading:g})"


class AlongPath(OrientationTarget):
    """Point the body x axis along the path tangent, plus a constant offset [rad].

    ``theta_d = theta_c + offset``, ``theta_d_dot = kappa s_dot``,
    ``theta_d_ddot = dkappa/ds s_dot^2 + kappa s_ddot``.
    """

    def __init__(self, offset: float = 0.0):
        self.offset = as_finite_float("offset", offset)

    def reference(self, context: OrientationContext) -> tuple[float, float, float]:
        """Return the path heading (plus offset) and its derivatives."""
        return context.theta_c + self.offset, context.theta_c_dot, context.theta_c_ddot

    def __repr__(self) -> str:
        return f"AlongPath(offset={self.offset:g})"


class FacePoint(OrientationTarget):
    """Keep the body x axis pointing at a fixed point (e.g. a structure to film).

    With ``d = point - p`` (vehicle to point): ``theta_d = atan2(d_y, d_x)``,
    ``theta_d_dot = (d_x d_y' - d_y d_x') / |d|^2`` and
    ``theta_d_ddot = (d_x d_y'' - d_y d_x'') / |d|^2 - 2 (d . d') (d_x d_y' - d_y d_x') / |d|^4``
    where ``d' = -p_dot`` and ``d'' = -p_ddot``.

    Parameters
    ----------
    point
        The point to face (2,) [m].
    min_distance
        Closer than this [m] the bearing is ill-defined: the target then holds the current
        heading (``theta_d = theta_m``, zero derivatives). Default 0.5 m.
    """

    def __init__(self, point: tuple[float, float], min_distance: float = 0.5):
        where = as_finite_array("point", point, (2,))
        self.x, self.y = float(where[0]), float(where[1])
        self.min_distance = check_positive("min_distance", min_distance)

    def reference(self, context: OrientationContext) -> tuple[float, float, float]:
        """Return the bearing to the point and its derivatives."""
        dx = self.x - context.x
        dy = self.y - context.y
        distance2 = dx * dx + dy * dy
        if distance2 < self.min_distance ** 2:
            return context.theta_m, 0.0, 0.0
        ddx, ddy = -context.x_dot, -context.y_dot
        dddx, dddy = -context.x_ddot, -context.y_ddot
        cross = dx * ddy - dy * ddx
        rate = cross / distance2
        accel = (dx * dddy - dy * dddx) / distance2 \
            - 2.0 * (dx * ddx + dy * ddy) * cross / (distance2 * distance2)
        bearing = math.atan2(dy, dx)
        # keep the reference continuous with the (unwrapped) heading
        bearing += 2.0 * math.pi * round((context.theta_m - bearing) / (2.0 * math.pi))
        return bearing, rate, accel

    def __repr__(self) -> str:
        return f"FacePoint(({self.x:g}, {self.y:g}), min_distance={self.min_distance:g})"
