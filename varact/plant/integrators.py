"""Fixed-step and adaptive integration of ``x_dot = f(t, x)`` over one control step."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from numpy.typing import NDArray
from scipy.integrate import solve_ivp

from varact.errors import ValidationError

__all__ = ["FLOAT_INTEGRATORS", "INTEGRATORS", "integrate", "rk2_step_floats",
           "rk4_step_floats"]

Derivative = Callable[[float, NDArray[np.float64]], NDArray[np.float64]]


def rk4_step(f: Derivative, t: float, x: NDArray, h: float) -> NDArray:
    """One classical fourth-order Runge-Kutta step of size ``h``."""
    k1 = f(t, x)
    k2 = f(t + 0.5 * h, x + 0.5 * h * k1)
    k3 = f(t + 0.5 * h, x + 0.5 * h * k2)
    k4 = f(t + h, x + h * k3)
    return x + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)


def rk2_step(f: Derivative, t: float, x: NDArray, h: float) -> NDArray:
    """One second-order (midpoint) Runge-Kutta step of size ``h``."""
    k1 = f(t, x)
    return x + h * f(t + 0.5 * h, x + 0.5 * h * k1)


INTEGRATORS: dict[str, Callable[[Derivative, float, NDArray, float], NDArray]] = {
    "rk4": rk4_step,
    "rk2": rk2_step,
}

FloatDerivative = Callable[[float, tuple[float, ...]], tuple[float, ...]]
State6 = tuple[float, float, float, float, float, float]


def rk4_step_floats(f: FloatDerivative, t: float, x: State6, h: float) -> State6:
    """:func:`rk4_step` on the six floats of a planar state.

    The same operations in the same order, so the same result bit for bit; written out, as
    NumPy's per-call cost on a 6-vector is larger than the arithmetic.
    """
    hh = 0.5 * h
    x0, x1, x2, x3, x4, x5 = x
    a0, a1, a2, a3, a4, a5 = f(t, x)
    b0, b1, b2, b3, b4, b5 = f(t + hh, (x0 + hh * a0, x1 + hh * a1, x2 + hh * a2,
                                        x3 + hh * a3, x4 + hh * a4, x5 + hh * a5))
    c0, c1, c2, c3, c4, c5 = f(t + hh, (x0 + hh * b0, x1 + hh * b1, x2 + hh * b2,
                                        x3 + hh * b3, x4 + hh * b4, x5 + hh * b5))
    d0, d1, d2, d3, d4, d5 = f(t + h, (x0 + h * c0, x1 + h * c1, x2 + h * c2,
                                       x3 + h * c3, x4 + h * c4, x5 + h * c5))
    h6 = h / 6.0
    return (x0 + h6 * (a0 + 2.0 * b0 + 2.0 * c0 + d0), x1 + h6 * (a1 + 2.0 * b1 + 2.0 * c1 + d1),
            x2 + h6 * (a2 + 2.0 * b2 + 2.0 * c2 + d2), x3 + h6 * (a3 + 2.0 * b3 + 2.0 * c3 + d3),
            x4 + h6 * (a4 + 2.0 * b4 + 2.0 * c4 + d4), x5 + h6 * (a5 + 2.0 * b5 + 2.0 * c5 + d5))


def rk2_step_floats(f: FloatDerivative, t: float, x: State6, h: float) -> State6:
    """:func:`rk2_step` on the six floats of a planar state (same operations, same order)."""
    hh = 0.5 * h
    x0, x1, x2, x3, x4, x5 = x
    a0, a1, a2, a3, a4, a5 = f(t, x)
    b0, b1, b2, b3, b4, b5 = f(t + hh, (x0 + hh * a0, x1 + hh * a1, x2 + hh * a2,
                                        x3 + hh * a3, x4 + hh * a4, x5 + hh * a5))
    return (x0 + h * b0, x1 + h * b1, x2 + h * b2, x3 + h * b3, x4 + h * b4, x5 + h * b5)


#: the float twins of :data:`INTEGRATORS`
FLOAT_INTEGRATORS: dict[str, Callable[[FloatDerivative, float, tuple, float], tuple]] = {
    "rk4": rk4_step_floats,
    "rk2": rk2_step_floats,
}


def integrate(
    f: Derivative,
    t: float,
    x: NDArray[np.float64],
    dt: float,
    method: str = "rk4",
    substeps: int = 1,
    rtol: float = 1e-9,
    atol: float = 1e-12,
) -> NDArray[np.float64]:
    """Integrate ``x_dot = f(t, x)`` from ``t`` to ``t + dt``.

    Parameters
    ----------
    method
        ``"rk4"`` (default), ``"rk2"`` (fixed steps of ``dt / substeps``) or ``"adaptive"``
        (scipy ``solve_ivp`` with RK45 at tolerances ``rtol``, ``atol``).
    substeps
        Number of fixed steps inside ``dt`` (ignored by ``"adaptive"``).
    """
    if method == "adaptive":
        solution = solve_ivp(f, (t, t + dt), x, method="RK45", rtol=rtol, atol=atol)
        if not solution.success:  # pragma: no cover - RK45 on a smooth model does not fail
            raise RuntimeError(f"solve_ivp failed: {solution.message}")
        return solution.y[:, -1]
    try:
        step = INTEGRATORS[method]
    except KeyError:
        raise ValidationError("method", f"one of {sorted(INTEGRATORS) + ['adaptive']}",
                              method) from None
    if isinstance(substeps, bool) or not isinstance(substeps, (int, np.integer)) \
            or substeps < 1:
        raise ValidationError("substeps", "a positive integer", substeps)
    h = dt / substeps
    for k in range(substeps):
        x = step(f, t + k * h, x, h)
    return x
