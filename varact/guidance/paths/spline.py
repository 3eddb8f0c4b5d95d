"""Interpolating spline through sampled points, followed by arc length."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.interpolate import make_interp_spline

from varact._validation import as_finite_array
from varact.errors import ValidationError
from varact.guidance.paths._arclength import ArcLengthCurve

__all__ = ["Spline"]


class Spline(ArcLengthCurve):
    """An interpolating B-spline through points, reparametrised by exact arc length.

    Parameters
    ----------
    points
        Way points (m, 2) [m], at least ``degree + 1`` of them (``degree + 2`` if closed),
        consecutive points distinct.
    closed
        Periodic spline through the points back to the first one (the first point need not
        be repeated). Default open (not-a-knot ends).
    degree
        Odd spline degree: 3 (default, curvature continuous) or 5 (curvature rate continuous
        too, smoother for law C').
    resolution
        Arc-length table intervals (default: 16 per input interval, at least 512).

    Notes
    -----
    The spline parameter is the cumulative chord length; arc length is computed exactly from
    it (see :class:`~varact.guidance.paths.Parametric`). A degree-3 spline is C2, so curvature
    is continuous and its rate is piecewise continuous.
    """

    def __init__(self, points: ArrayLike, closed: bool = False, degree: int = 3,
                 resolution: int | None = None):
        data = as_finite_array("points", points, (None, 2))
        if degree not in (3, 5):
            raise ValidationError("degree", "3 or 5", degree)
        if closed:
            if np.hypot(*(data[-1] - data[0])) > 0.0:
                data = np.vstack([data, data[:1]])
        minimum = degree + (2 if closed else 1)
        if data.shape[0] < minimum:
            raise ValidationError("points", f"at least {minimum} points for degree {degree}",
                                  f"{data.shape[0]} points")
        chords = np.hypot(*np.diff(data, axis=0).T)
        if chords.min() <= 1e-12 * max(chords.max(), 1.0):
            raise ValidationError("points", "distinct consecutive points", data)
        knots = np.concatenate(([0.0], np.cumsum(chords)))
        self.points = data
        self.degree = degree
        self._spline = make_interp_spline(knots, data, k=degree,
                                          bc_type="periodic" if closed else None)
        self._d = [self._spline] + [self._spline.derivative(k) for k in (1, 2, 3)]
        self.t_start = 0.0
        self.t_end = float(knots[-1])
        count = resolution if resolution is not None else max(512, 16 * (data.shape[0] - 1))
        self._build_table(int(count), True if closed else False)

    def _derivatives(self, t: NDArray[np.float64], order: int) -> NDArray[np.float64]:
        t = np.clip(np.asarray(t, dtype=float), self.t_start, self.t_end)
        result = np.empty((order + 1, 2, t.size))
        for k in range(order + 1):
            result[k] = self._d[k](t).T
        return result

    def __repr__(self) -> str:
        return (f"Spline({self.points.shape[0]} points, degree={self.degree}, "
                f"length={self.length:.6g} m, closed={self.closed})")
