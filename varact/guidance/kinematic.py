"""The kinematic path-following law of Lapierre, Soetanto and Pascoal (2006), eq. 5.

For a unicycle (or any vehicle whose course can be commanded directly, a "perfect inner
loop") moving at speed ``nu > 0``, the course-rate command

``psi_dot = delta_dot - gamma y1 nu (sin psi - sin delta) / (psi - delta) - k2 (psi - delta)``

with the virtual target ``s_dot = nu cos psi + k_s s1`` makes the Lyapunov function (eq. 6)
``L = (s1^2 + y1^2 + (psi - delta)^2 / gamma) / 2`` non-increasing:
``L_dot = -k_s s1^2 + y1 nu sin(delta) - (k2 / gamma) (psi - delta)^2 <= 0`` (the report drops
the ``k2``). Here ``psi`` must be the continuous (unwrapped) course error, so that ``L`` is
continuous. This law is the kinematic reference the dynamic laws C and C' are checked
against.
"""

from __future__ import annotations

import math

from varact._validation import check_positive
from varact.errors import ValidationError
from varact.guidance.approach import ApproachAngle

__all__ = ["KinematicCourseLaw", "lyapunov"]


def _sin_difference_ratio(psi: float, delta: float) -> float:
    """``(sin psi - sin delta) / (psi - delta)``, continuous at ``psi = delta``."""
    half = 0.5 * (psi - delta)
    if abs(half) < 1e-6:
        sinc = 1.0 - half * half / 6.0
    else:
        sinc = math.sin(half) / half
    return math.cos(0.5 * (psi + delta)) * sinc


def lyapunov(s1: float, y1: float, psi: float, delta: float, gamma: float) -> float:
    """Eq. 6: ``(s1^2 + y1^2 + (psi - delta)^2 / gamma) / 2``."""
    return 0.5 * (s1 * s1 + y1 * y1 + (psi - delta) ** 2 / gamma)


class KinematicCourseLaw:
    """Course-rate command of eq. 5 for a vehicle with a commanded course.

    Parameters
    ----------
    approach
        Approach angle (default ``ApproachAngle()``).
    gamma
        Weight of the heading term in the Lyapunov function [1/m^2] (psi in rad), > 0
        (default 1).
    k2
        Course gain [1/s], > 0 (default 1).
    """

    def __init__(self, approach: ApproachAngle | None = None, gamma: float = 1.0,
                 k2: float = 1.0):
        self.approach = approach if approach is not None else ApproachAngle()
        if not isinstance(self.approach, ApproachAngle):
            raise ValidationError("approach", "an ApproachAngle", approach)
        self.gamma = check_positive("gamma", gamma)
        self.k2 = check_positive("k2", k2)

    def course_rate(self, nu: float, psi: float, y1: float, y1_dot: float) -> float:
        """Return the commanded ``psi_dot`` [rad/s] (``psi`` unwrapped, [rad])."""
        delta, delta_dot, _ = self.approach.rates(y1, y1_dot)
        return (delta_dot - self.gamma * y1 * nu * _sin_difference_ratio(psi, delta)
                - self.k2 * (psi - delta))
