"""Fixed-step and adaptive integration of ``x_dot = f(t, x)`` over one control step."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from numpy.typing import NDArray
from scipy.integrate import solve_ivp

from varact.errors import ValidationError

__all__ = ["INTEGRATORS", "integrate"]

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
