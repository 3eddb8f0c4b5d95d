"""Path-following errors in the Frenet frame of the virtual target, and their derivatives.

Notation (DESIGN.md): the vehicle at ``(x, y)`` with heading ``theta_m`` moves with body
velocity ``(u, v)``, speed ``nu = sqrt(u^2 + v^2)`` and sideslip ``beta = atan2(v, u)``. The
virtual target at arc length ``s`` sits at ``p(s)`` with tangent heading ``theta_c``. Then

- ``(s1, y1) = R(theta_c)^T ((x, y) - p(s))`` (along-track and cross-track errors) [m];
- ``psi = theta_m + beta - theta_c``, wrapped to (-pi, pi] (course relative to the path);
- ``s1_dot = nu cos(psi) - s_dot (1 - kappa y1)`` and ``y1_dot = nu sin(psi) - kappa s_dot s1``
  (the source report's eq. 8), for any virtual-target speed ``s_dot``.

The second derivatives follow by differentiating these once more (with ``kappa`` varying along
the path, ``dkappa/dt = dkappa/ds s_dot``). All functions here work on plain floats: they are
called every control step.
"""

from __future__ import annotations

import math

__all__ = [
    "course_error",
    "error_accelerations",
    "error_rates",
    "frenet_errors",
    "target_acceleration",
    "target_rate",
    "wrap_angle",
]

_TWO_PI = 2.0 * math.pi


def wrap_angle(angle: float) -> float:
    """Wrap an angle [rad] to (-pi, pi]."""
    return math.pi - (math.pi - angle) % _TWO_PI


def frenet_errors(x: float, y: float, x_path: float, y_path: float,
                  theta_c: float) -> tuple[float, float]:
    """Return ``(s1, y1)`` [m]: the vehicle position in the Frenet frame at the target."""
    dx = x - x_path
    dy = y - y_path
    c = math.cos(theta_c)
    s = math.sin(theta_c)
    return c * dx + s * dy, -s * dx + c * dy


def course_error(theta_m: float, beta: float, theta_c: float) -> float:
    """Return ``psi = theta_m + beta - theta_c`` wrapped to (-pi, pi] [rad]."""
    return wrap_angle(theta_m + beta - theta_c)


def target_rate(nu: float, psi: float, s1: float, k_s: float) -> float:
    """Virtual-target law ``s_dot = nu cos(psi) + k_s s1`` [m/s]."""
    return nu * math.cos(psi) + k_s * s1


def error_rates(nu: float, psi: float, s1: float, y1: float, kappa: float,
                s_dot: float) -> tuple[float, float]:
    """Return ``(s1_dot, y1_dot)`` [m/s] (eq. 8)."""
    return (nu * math.cos(psi) - s_dot * (1.0 - kappa * y1),
            nu * math.sin(psi) - kappa * s_dot * s1)


def target_acceleration(nu: float, nu_dot: float, psi: float, psi_dot: float,
                        s1_dot: float, k_s: float) -> float:
    """Return ``s_ddot`` [m/s^2] for the law ``s_dot = nu cos(psi) + k_s s1``."""
    return nu_dot * math.cos(psi) - nu * math.sin(psi) * psi_dot + k_s * s1_dot


def error_accelerations(
    nu: float, nu_dot: float, psi: float, psi_dot: float,
    s1: float, y1: float, s1_dot: float, y1_dot: float,
    kappa: float, dkappa: float, s_dot: float, s_ddot: float,
) -> tuple[float, float]:
    """Return ``(s1_ddot, y1_ddot)`` [m/s^2], the derivatives of :func:`error_rates`.

    Parameters
    ----------
    nu, nu_dot
        Speed [m/s] and its rate [m/s^2].
    psi, psi_dot
        Course error [rad] and its rate [rad/s].
    s1, y1, s1_dot, y1_dot
        Frenet errors [m] and their rates [m/s].
    kappa, dkappa
        Curvature [1/m] and ``dkappa/ds`` [1/m^2] at the target.
    s_dot, s_ddot
        Target speed [m/s] and acceleration [m/s^2].
    """
    kappa_dot = dkappa * s_dot
    c = math.cos(psi)
    s = math.sin(psi)
    s1_ddot = (nu_dot * c - nu * s * psi_dot - s_ddot * (1.0 - kappa * y1)
               + s_dot * (kappa_dot * y1 + kappa * y1_dot))
    y1_ddot = (nu_dot * s + nu * c * psi_dot
               - (kappa_dot * s_dot + kappa * s_ddot) * s1 - kappa * s_dot * s1_dot)
    return s1_ddot, y1_ddot
