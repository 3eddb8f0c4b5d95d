"""The approach angle ``delta(y1) = -theta_a tanh(k_delta y1)`` and its time derivatives."""

from __future__ import annotations

import math

from varact._validation import check_in_interval, check_positive

__all__ = ["ApproachAngle"]


class ApproachAngle:
    """Desired course relative to the path as a function of the cross-track error.

    ``delta = -theta_a tanh(k_delta y1)``: zero on the path, tending to ``-+theta_a`` far
    from it, so the vehicle approaches at most at ``theta_a`` from the tangent. It satisfies
    ``y1 sin(delta) <= 0`` (it always steers towards the path), which the convergence proof
    needs.

    Parameters
    ----------
    theta_a
        Largest approach angle [rad], in (0, pi/2] (default pi/2, the seed's value).
    k_delta
        Steepness [1/m], > 0 (default 1).
    """

    __slots__ = ("k_delta", "theta_a")

    def __init__(self, theta_a: float = 0.5 * math.pi, k_delta: float = 1.0):
        self.theta_a = check_in_interval("theta_a", theta_a, 0.0, 0.5 * math.pi, low_open=True)
        self.k_delta = check_positive("k_delta", k_delta)

    def __call__(self, y1: float) -> float:
        """Return ``delta(y1)`` [rad]."""
        return -self.theta_a * math.tanh(self.k_delta * y1)

    def rates(self, y1: float, y1_dot: float, y1_ddot: float = 0.0) -> tuple[float, float, float]:
        """Return ``(delta, delta_dot, delta_ddot)`` from ``y1`` [m] and its derivatives.

        With ``T = tanh(k y1)`` and ``sech^2 = 1 - T^2``:
        ``delta_dot = -theta_a k sech^2 y1_dot`` and
        ``delta_ddot = -theta_a k sech^2 (y1_ddot - 2 k T y1_dot^2)``.
        """
        delta, delta_dot, gain, tanh = self._first_rates(y1, y1_dot)
        return delta, delta_dot, self._second_rate(gain, tanh, y1_dot, y1_ddot)

    def _first_rates(self, y1: float, y1_dot: float) -> tuple[float, float, float, float]:
        """``(delta, delta_dot, gain, T)``: :meth:`rates` up to ``delta_dot``, for the laws.

        ``gain = -theta_a k sech^2``; with ``T`` it gives ``delta_ddot`` once ``y1_ddot`` is
        known (:meth:`_second_rate`). The operations of :meth:`rates`, in its order.
        """
        k = self.k_delta
        tanh = math.tanh(k * y1)
        gain = -self.theta_a * k * (1.0 - tanh * tanh)
        return -self.theta_a * tanh, gain * y1_dot, gain, tanh

    def _second_rate(self, gain: float, tanh: float, y1_dot: float, y1_ddot: float) -> float:
        """``delta_ddot`` from :meth:`_first_rates`' ``gain`` and ``T``."""
        return gain * (y1_ddot - 2.0 * self.k_delta * tanh * y1_dot * y1_dot)

    def __repr__(self) -> str:
        return f"ApproachAngle(theta_a={self.theta_a:g}, k_delta={self.k_delta:g})"


def first_rates(approach: ApproachAngle, y1: float, y1_dot: float
                ) -> tuple[float, float, float | None, float | None]:
    """``(delta, delta_dot, gain, T)`` for a law's step, ``delta_ddot`` to follow.

    An :class:`ApproachAngle` itself gives :meth:`ApproachAngle._first_rates` (what
    :meth:`~ApproachAngle.rates` computes, in its order); a subclass, which may override
    ``rates``, gives its ``rates`` with ``gain`` and ``T`` None. :func:`second_rate` takes the
    same four values.
    """
    if type(approach) is ApproachAngle:
        return approach._first_rates(y1, y1_dot)
    delta, delta_dot, _ = approach.rates(y1, y1_dot)
    return delta, delta_dot, None, None


def second_rate(approach: ApproachAngle, y1: float, y1_dot: float, y1_ddot: float,
                gain: float | None, tanh: float | None) -> float:
    """``delta_ddot`` once ``y1_ddot`` is known, from what :func:`first_rates` returned."""
    if gain is not None:
        return approach._second_rate(gain, tanh, y1_dot, y1_ddot)
    return approach.rates(y1, y1_dot, y1_ddot)[2]
