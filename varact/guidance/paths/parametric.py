"""Parametric curve ``(x(t), y(t))`` reparametrised by arc length, and the seed's test curve."""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from math import factorial

import numpy as np
from numpy.typing import NDArray

from varact._validation import as_finite_float, check_positive
from varact.errors import ValidationError
from varact.guidance.paths._arclength import ArcLengthCurve
from varact.guidance.paths._expression import compile_expression

__all__ = ["Parametric", "seed_test_curve"]

CurveFunction = Callable[[NDArray[np.float64]], NDArray[np.float64]]

_STENCIL = np.arange(-4, 5, dtype=float)


def _stencil_weights() -> NDArray[np.float64]:
    """Central 9-point finite-difference weights for derivatives 0..3, shape (4, 9)."""
    powers = np.arange(_STENCIL.size)
    vandermonde = _STENCIL[None, :] ** powers[:, None] / np.array(
        [factorial(p) for p in powers])[:, None]
    weights = np.linalg.solve(vandermonde, np.eye(_STENCIL.size)[:, :4]).T
    weights[0] = 0.0
    weights[0, 4] = 1.0
    return weights


_WEIGHTS = _stencil_weights()


def _as_function(name: str, value: str | CurveFunction,
                 probe: NDArray[np.float64]) -> CurveFunction:
    """Turn a callable or an expression string into a vectorised function of t."""
    if isinstance(value, str):
        function = compile_expression(name, value)
    elif callable(value):
        function = value
    else:
        raise ValidationError(name, "a callable of t or a numpy expression string", value)
    try:
        result = np.asarray(function(probe), dtype=float)
        vectorised = result.shape == probe.shape
    except Exception:  # a scalar-only callable (math.cos, ...)
        vectorised = False
    if not vectorised:
        scalar = np.vectorize(function, otypes=[float])
        try:
            result = scalar(probe)
        except Exception as error:
            raise ValidationError(name, "a function of t returning real numbers", value,
                                  f"calling it failed: {error}") from None
        function = scalar
    if not np.isfinite(result).all():
        raise ValidationError(name, "finite values on the parameter range", result)
    return function


class Parametric(ArcLengthCurve):
    """A curve ``(x(t), y(t))``, ``t`` in ``[t_start, t_end]``, followed by arc length.

    Parameters
    ----------
    x, y
        Callables of ``t`` (vectorised numpy functions preferred; scalar ones are wrapped) or
        numpy expression strings such as ``"5 + 14*cos(t)"`` [m].
    t_range
        ``(t_start, t_end)``, ``t_start < t_end``.
    derivatives
        Optional exact derivatives, a sequence of up to three pairs
        ``[(dx, dy), (ddx, ddy), (dddx, dddy)]`` (callables or strings). Orders not given are
        computed by a central 9-point finite-difference stencil of step ``fd_step``.
    closed
        ``None`` (default): detected (end meets start with the same tangent); ``True`` demands
        it; ``False`` forces an open path.
    resolution
        Number of table intervals in ``t`` (default 1024).
    fd_step
        Finite-difference step in ``t`` (default ``1e-3 (t_end - t_start)``).

    Notes
    -----
    The curve must be regular (``|p'(t)| > 0``); a cusp raises. Curvature and its rate are
    ``kappa = (x'y'' - y'x'') / |p'|^3`` and ``dkappa/ds = (dkappa/dt) / |p'|``. With
    finite-difference derivatives, curvature is accurate to about 1e-9 relative and its rate
    to about 1e-7 for a curve of unit-order scale (round-off of the stencil dominates).
    """

    def __init__(
        self,
        x: str | CurveFunction,
        y: str | CurveFunction,
        t_range: tuple[float, float],
        derivatives: Sequence[tuple[str | CurveFunction, str | CurveFunction]] | None = None,
        closed: bool | None = None,
        resolution: int = 1024,
        fd_step: float | None = None,
    ):
        try:
            start, end = t_range
        except (TypeError, ValueError):
            raise ValidationError("t_range", "a pair (t_start, t_end)", t_range) from None
        self.t_start = as_finite_float("t_range[0]", start)
        self.t_end = as_finite_float("t_range[1]", end)
        if not self.t_end > self.t_start:
            raise ValidationError("t_range", "t_start < t_end", t_range)
        probe = np.linspace(self.t_start, self.t_end, 7)
        self._x = _as_function("x", x, probe)
        self._y = _as_function("y", y, probe)
        self._exact: list[tuple[CurveFunction, CurveFunction]] = []
        for order, pair in enumerate(derivatives or (), start=1):
            if order > 3 or len(pair) != 2:
                raise ValidationError("derivatives",
                                      "up to three pairs [(dx, dy), (ddx, ddy), (dddx, dddy)]",
                                      derivatives)
            self._exact.append((_as_function(f"derivatives[{order - 1}][0]", pair[0], probe),
                                _as_function(f"derivatives[{order - 1}][1]", pair[1], probe)))
        self.fd_step = (check_positive("fd_step", fd_step) if fd_step is not None
                        else 1e-3 * (self.t_end - self.t_start))
        self._build_table(int(resolution), closed)

    def _derivatives(self, t: NDArray[np.float64], order: int) -> NDArray[np.float64]:
        t = np.asarray(t, dtype=float)
        result = np.empty((order + 1, 2, t.size))
        exact = len(self._exact)
        if order > exact:
            grid = t[:, None] + self.fd_step * _STENCIL[None, :]
            values = (self._x(grid), self._y(grid))
            for k in range(exact + 1, order + 1):
                scale = self.fd_step ** -k
                result[k, 0] = values[0] @ _WEIGHTS[k] * scale
                result[k, 1] = values[1] @ _WEIGHTS[k] * scale
        result[0, 0] = self._x(t)
        result[0, 1] = self._y(t)
        for k in range(1, min(exact, order) + 1):
            dx, dy = self._exact[k - 1]
            result[k, 0] = dx(t)
            result[k, 1] = dy(t)
        return result

    def __repr__(self) -> str:
        return (f"Parametric(t in [{self.t_start:g}, {self.t_end:g}], length={self.length:.6g} m, "
                f"closed={self.closed})")


def seed_test_curve(t_end: float = 4.0 * math.pi, exact_derivatives: bool = True) -> Parametric:
    """The source report's default test curve ``p(t) = 5 + 14 (cos t, sin 0.9 t)`` [m].

    Parameters
    ----------
    t_end
        End of the parameter range, starting at ``t = 0`` (default ``4 pi``, an open path of
        about 170 m). The curve has cusps (``p'(t) = 0``) at ``t = 5 pi`` and ``15 pi``, so
        ``t_end`` must stay below ``5 pi``.
    exact_derivatives
        Use the closed-form derivatives (default) rather than finite differences.
    """
    t_end = as_finite_float("t_end", t_end)
    if not 0.0 < t_end < 5.0 * math.pi:
        raise ValidationError("t_end", "a value in (0, 5 pi)", t_end,
                              "The curve has a cusp at t = 5 pi.")
    exact = [
        (lambda t: -14.0 * np.sin(t), lambda t: 12.6 * np.cos(0.9 * t)),
        (lambda t: -14.0 * np.cos(t), lambda t: -11.34 * np.sin(0.9 * t)),
        (lambda t: 14.0 * np.sin(t), lambda t: -10.206 * np.cos(0.9 * t)),
    ]
    return Parametric(
        lambda t: 5.0 + 14.0 * np.cos(t),
        lambda t: 5.0 + 14.0 * np.sin(0.9 * t),
        (0.0, t_end),
        derivatives=exact if exact_derivatives else None,
    )
