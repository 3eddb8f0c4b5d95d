"""Arc-length reparametrisation of a regular curve given by its derivatives in a parameter t.

The table is built once: ``intervals`` equal steps in ``t``, the arc length of each by
Gauss-Legendre quadrature (exact to rounding for smooth curves at the default resolution), and
the unwrapped tangent heading at the nodes. Evaluating at ``s`` finds ``t(s)`` from a cubic
Hermite guess on the table (``dt/ds = 1/|p'(t)|`` at the nodes) refined by Newton steps whose
residual ``s(t) - s`` is again computed by Gauss-Legendre quadrature from the nearest node, so
the reparametrisation is accurate to about 1e-13 of the length, not to the table spacing.
"""

from __future__ import annotations

import bisect
import math
from abc import abstractmethod

import numpy as np
from numpy.typing import NDArray

from varact.errors import ValidationError
from varact.guidance.paths.base import Path

__all__ = ["ArcLengthCurve"]

_GAUSS_ORDER = 10
_NODES, _WEIGHTS = np.polynomial.legendre.leggauss(_GAUSS_ORDER)
_UNIT_NODES = 0.5 * (_NODES + 1.0)  # on [0, 1]
_UNIT_WEIGHTS = 0.5 * _WEIGHTS


class ArcLengthCurve(Path):
    """Base of paths given by a parameter ``t`` in ``[t_start, t_end]``.

    Subclasses implement :meth:`_derivatives` and call :meth:`_build_table` at the end of
    their constructor.
    """

    t_start: float
    t_end: float

    @abstractmethod
    def _derivatives(self, t: NDArray[np.float64], order: int) -> NDArray[np.float64]:
        """Return derivatives 0..order of ``(x, y)`` at ``t`` (m,), shape (order+1, 2, m)."""

    # -- table --------------------------------------------------------------------------------
    def _build_table(self, intervals: int, closed: bool | None) -> None:
        if intervals < 8:
            raise ValidationError("resolution", "at least 8 table intervals", intervals)
        nodes = np.linspace(self.t_start, self.t_end, intervals + 1)
        step = nodes[1] - nodes[0]
        inner = (nodes[:-1, None] + step * _UNIT_NODES[None, :]).ravel()
        speed_inner = self._speed(inner).reshape(intervals, _GAUSS_ORDER)
        pieces = step * (speed_inner @ _UNIT_WEIGHTS)
        arc = np.concatenate(([0.0], np.cumsum(pieces)))
        first = self._derivatives(nodes, 1)[1]
        speed_nodes = np.hypot(first[0], first[1])
        smallest = min(speed_inner.min(), speed_nodes.min())
        if not smallest > 1e-9 * max(float(speed_nodes.mean()), 1e-300):
            where = nodes[int(np.argmin(speed_nodes))]
            raise ValidationError(
                "curve", "a regular curve (|dp/dt| > 0 everywhere)",
                f"|dp/dt| = {smallest:.3g} near t = {where:.6g}",
                "The tangent is undefined where the derivative vanishes (a cusp); restrict the "
                "parameter range.",
            )
        heading = np.unwrap(np.arctan2(first[1], first[0]))
        if np.abs(np.diff(heading)).max() > 0.5 * math.pi:
            raise ValidationError("resolution", "a table fine enough to follow the heading",
                                  intervals, "Increase resolution.")
        self.length = float(arc[-1])
        self._t_nodes = nodes.tolist()
        self._s_nodes = arc.tolist()
        self._v_nodes = speed_nodes.tolist()
        self._heading_nodes = heading.tolist()
        self._t_step = float(step)
        points = self._derivatives(np.array([self.t_start, self.t_end]), 1)
        gap = math.hypot(*(points[0, :, 1] - points[0, :, 0]))
        turn = float(heading[-1] - heading[0])
        laps = round(turn / (2.0 * math.pi))
        kink = abs(turn - 2.0 * math.pi * laps)
        closes = gap <= 1e-9 * max(self.length, 1.0) and kink <= 1e-7
        if closed is None:
            self.closed = closes
        elif closed and not closes:
            raise ValidationError("closed", "a curve whose end meets its start tangentially",
                                  f"an end {gap:.3g} m from the start, heading jump "
                                  f"{math.degrees(kink):.3g} deg")
        else:
            self.closed = bool(closed)
        self._total_turn = 2.0 * math.pi * laps if self.closed else turn
        self._cache_s = math.nan
        self._cache_value: tuple[float, float, float, float, float] = (0.0,) * 5

    def _speed(self, t: NDArray[np.float64]) -> NDArray[np.float64]:
        first = self._derivatives(t, 1)[1]
        return np.hypot(first[0], first[1])

    @property
    def total_turn(self) -> float:
        """``theta_c(L) - theta_c(0)`` [rad]."""
        return self._total_turn

    # -- reparametrisation --------------------------------------------------------------------
    def parameter_at(self, s: float) -> float:
        """Return the curve parameter ``t`` at arc length ``0 <= s <= length``."""
        s_nodes = self._s_nodes
        count = len(s_nodes) - 1
        k = min(max(bisect.bisect_right(s_nodes, s) - 1, 0), count - 1)
        s0, s1 = s_nodes[k], s_nodes[k + 1]
        t0 = self._t_nodes[k]
        h = s1 - s0
        sigma = (s - s0) / h
        # cubic Hermite guess of t(s) on the interval, slopes dt/ds = 1/|p'|
        h00 = (1 + 2 * sigma) * (1 - sigma) ** 2
        h10 = sigma * (1 - sigma) ** 2
        h01 = sigma * sigma * (3 - 2 * sigma)
        h11 = sigma * sigma * (sigma - 1)
        t = (h00 * t0 + h01 * self._t_nodes[k + 1]
             + h * (h10 / self._v_nodes[k] + h11 / self._v_nodes[k + 1]))
        # Newton on s(t) - s; it converges quadratically, so once the residual is below
        # 1e-8 of the length the corrected t is accurate to rounding.
        tolerance = 1e-8 * max(self.length, 1.0)
        points = np.empty(_GAUSS_ORDER + 1)
        for _ in range(8):
            span = t - t0
            points[:-1] = t0 + span * _UNIT_NODES
            points[-1] = t
            speeds = self._speed(points)
            residual = s0 + span * float(speeds[:-1] @ _UNIT_WEIGHTS) - s
            t -= residual / speeds[-1]
            if abs(residual) <= tolerance:
                break
        return min(max(t, self.t_start), self.t_end)

    def _heading_near(self, t: float, raw: float) -> float:
        """Unwrap the heading ``raw`` at ``t`` against the table."""
        k = min(max(int((t - self.t_start) / self._t_step), 0), len(self._t_nodes) - 2)
        weight = (t - self._t_nodes[k]) / self._t_step
        guess = (1 - weight) * self._heading_nodes[k] + weight * self._heading_nodes[k + 1]
        return raw + 2.0 * math.pi * round((guess - raw) / (2.0 * math.pi))

    def _local(self, s: float) -> tuple[float, float, float, float, float]:
        if s == self._cache_s:
            return self._cache_value
        t = self.parameter_at(s)
        d = self._derivatives(np.array([t]), 3)[:, :, 0]
        xd, yd = d[1]
        xdd, ydd = d[2]
        xddd, yddd = d[3]
        speed2 = xd * xd + yd * yd
        speed = math.sqrt(speed2)
        cross = xd * ydd - yd * xdd
        kappa = cross / (speed2 * speed)
        dkappa_dt = (xd * yddd - yd * xddd) / (speed2 * speed) \
            - 3.0 * cross * (xd * xdd + yd * ydd) / (speed2 * speed2 * speed)
        heading = self._heading_near(t, math.atan2(yd, xd))
        value = (float(d[0, 0]), float(d[0, 1]), heading, float(kappa), float(dkappa_dt / speed))
        self._cache_s = s
        self._cache_value = value
        return value
