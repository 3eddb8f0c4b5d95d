"""Ocean current fields in the inertial (earth) frame.

A current field gives the water velocity ``V_c(t, p) = (V_x, V_y)`` [m/s] at time ``t`` [s] and
inertial position ``p = (x, y)`` [m]. The plant needs two things from it:

- the current in the body frame, ``nu_c = (R(theta)^T V_c, 0)`` (the water does not rotate);
- its rate of change as seen from the moving body frame: with ``(u_c, v_c) = R^T V_c``,
  ``d/dt (R^T V_c) = (r v_c, -r u_c) + R^T (dV_c/dt + (dV_c/dp) p_dot)``
  where ``p_dot = R nu`` is the velocity over ground.

:class:`CurrentField` turns a field's velocity and its derivative along the vehicle's path
(``dV_c/dt + (dV_c/dp) p_dot``, :meth:`CurrentField.rate`) into these body-frame quantities.
Fossen's relative-velocity model behind them assumes an irrotational current; a field that
varies in space is then an approximation, exact only for a uniform field.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections.abc import Callable

import numpy as np
from numpy.typing import ArrayLike, NDArray

from varact._validation import as_finite_array, as_finite_float, check_positive
from varact.errors import ValidationError

__all__ = ["CallableCurrent", "ConstantCurrent", "CurrentField", "body_current"]


class CurrentField(ABC):
    """A water velocity field ``V_c(t, x, y)`` in the inertial frame [m/s]."""

    @abstractmethod
    def velocity(self, t: float, position: NDArray[np.float64]) -> NDArray[np.float64]:
        """Return ``V_c = (V_x, V_y)`` [m/s] at time ``t`` [s] and position ``(x, y)`` [m]."""

    @abstractmethod
    def rate(self, t: float, position: NDArray[np.float64],
             ground_velocity: NDArray[np.float64]) -> NDArray[np.float64]:
        """Return ``dV_c/dt + (dV_c/dp) p_dot`` [m/s^2] along a path moving at ``p_dot``.

        ``ground_velocity`` is ``p_dot`` [m/s], inertial frame.
        """

    @property
    def is_steady_uniform(self) -> bool:
        """Whether the field is the same everywhere at all times (its rate is zero)."""
        return False


def body_current(
    current: CurrentField, t: float, state: NDArray[np.float64]
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Return the body-frame current ``nu_c`` (3,) and its rate ``nu_c_dot`` (3,).

    ``state`` is ``[x, y, theta_m, u, v, r]`` with ``(u, v)`` the velocity over ground in the
    body frame. The third entries (yaw) are zero: the current is a translation of the water.
    Units: m/s and m/s^2.
    """
    x, y, theta, u, v, r = state
    c, s = math.cos(theta), math.sin(theta)
    position = np.array([x, y])
    vx, vy = current.velocity(t, position)
    u_c = c * vx + s * vy
    v_c = -s * vx + c * vy
    nu_c = np.array([u_c, v_c, 0.0])
    if current.is_steady_uniform:
        ax = ay = 0.0
    else:
        ground = np.array([c * u - s * v, s * u + c * v])
        ax, ay = current.rate(t, position, ground)
    nu_c_dot = np.array([r * v_c + c * ax + s * ay, -r * u_c - s * ax + c * ay, 0.0])
    return nu_c, nu_c_dot


class ConstantCurrent(CurrentField):
    """A steady, uniform current.

    Parameters
    ----------
    velocity
        ``(V_x, V_y)`` [m/s] in the inertial frame.

    See Also
    --------
    ConstantCurrent.from_speed : the same from a speed and the direction the water flows to.
    """

    def __init__(self, velocity: ArrayLike):
        self._velocity = as_finite_array("velocity", velocity, (2,)).copy()
        self._velocity.setflags(write=False)

    @classmethod
    def from_speed(cls, speed: float, direction: float) -> ConstantCurrent:
        """A current of ``speed`` [m/s] flowing towards ``direction`` [rad from the x axis]."""
        speed = as_finite_float("speed", speed)
        if speed < 0:
            raise ValidationError("speed", "a speed >= 0 m/s", speed,
                                  "Give the direction the water flows to instead of a sign.")
        direction = as_finite_float("direction", direction)
        return cls([speed * math.cos(direction), speed * math.sin(direction)])

    @property
    def is_steady_uniform(self) -> bool:
        """Always true."""
        return True

    def velocity(self, t: float, position: NDArray[np.float64]) -> NDArray[np.float64]:
        """Return the constant ``(V_x, V_y)`` [m/s]."""
        return self._velocity

    def rate(self, t: float, position: NDArray[np.float64],
             ground_velocity: NDArray[np.float64]) -> NDArray[np.float64]:
        """Return zero [m/s^2]."""
        return np.zeros(2)

    def __repr__(self) -> str:
        return f"ConstantCurrent(velocity={self._velocity.tolist()})"


class CallableCurrent(CurrentField):
    """A current given by a function ``V_c(t, x, y) -> (V_x, V_y)`` [m/s].

    Covers time-varying currents (ignore ``x, y``) and fields that vary in space.

    Parameters
    ----------
    function
        ``(t, x, y) -> (V_x, V_y)`` [m/s], inertial frame.
    time_derivative
        Optional ``(t, x, y) -> dV_c/dt`` [m/s^2]. Without it, a central difference of step
        ``step_time`` is used.
    gradient
        Optional ``(t, x, y) -> dV_c/dp`` (2 x 2, ``[i, j] = dV_i/dp_j``) [1/s]. Without it,
        central differences of step ``step_length`` are used.
    step_time, step_length
        Finite-difference steps [s] and [m] when a derivative is not given.
    """

    def __init__(
        self,
        function: Callable[[float, float, float], ArrayLike],
        time_derivative: Callable[[float, float, float], ArrayLike] | None = None,
        gradient: Callable[[float, float, float], ArrayLike] | None = None,
        step_time: float = 1e-4,
        step_length: float = 1e-3,
    ):
        for name, value in (("function", function), ("time_derivative", time_derivative),
                            ("gradient", gradient)):
            if value is not None and not callable(value):
                raise ValidationError(name, "a callable (t, x, y) -> array", value)
        if function is None:
            raise ValidationError("function", "a callable (t, x, y) -> (V_x, V_y)", function)
        self.function = function
        self.time_derivative = time_derivative
        self.gradient = gradient
        self.step_time = check_positive("step_time", step_time)
        self.step_length = check_positive("step_length", step_length)

    def _value(self, t: float, x: float, y: float) -> NDArray[np.float64]:
        return as_finite_array("current velocity V_c(t, x, y)", self.function(t, x, y), (2,))

    def velocity(self, t: float, position: NDArray[np.float64]) -> NDArray[np.float64]:
        """Return ``V_c(t, x, y)`` [m/s]."""
        return self._value(t, position[0], position[1])

    def rate(self, t: float, position: NDArray[np.float64],
             ground_velocity: NDArray[np.float64]) -> NDArray[np.float64]:
        """Return ``dV_c/dt + (dV_c/dp) p_dot`` [m/s^2] (analytic where given, else differences)."""
        x, y = position
        if self.time_derivative is not None:
            dv_dt = as_finite_array("time_derivative(t, x, y)", self.time_derivative(t, x, y),
                                    (2,))
        else:
            h = self.step_time
            dv_dt = (self._value(t + h, x, y) - self._value(t - h, x, y)) / (2.0 * h)
        if self.gradient is not None:
            jacobian = as_finite_array("gradient(t, x, y)", self.gradient(t, x, y), (2, 2))
        else:
            h = self.step_length
            jacobian = np.column_stack([
                (self._value(t, x + h, y) - self._value(t, x - h, y)) / (2.0 * h),
                (self._value(t, x, y + h) - self._value(t, x, y - h)) / (2.0 * h),
            ])
        return dv_dt + jacobian @ np.asarray(ground_velocity, dtype=float)

    def __repr__(self) -> str:
        name = getattr(self.function, "__name__", type(self.function).__name__)
        return f"CallableCurrent({name})"
