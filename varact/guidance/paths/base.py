"""The interface every path implements, and the evaluation record it returns.

A path is a planar curve parametrised by arc length ``s`` [m]. For each ``s`` it gives the
point ``p(s)`` [m], the tangent heading ``theta_c(s)`` [rad] (continuous and unwrapped along
the path, never folded into (-pi, pi]), the signed curvature ``kappa(s) = dtheta_c/ds`` [1/m]
(positive when the path turns to the left, counter-clockwise) and ``dkappa/ds`` [1/m^2].

Closed paths wrap ``s`` modulo their length and keep ``theta_c`` continuous across laps
(``theta_c(s + L) = theta_c(s) + total_turn``, e.g. ``+2 pi`` for a counter-clockwise circle),
so a virtual target can run around them with a monotonic ``s``. Open paths never extrapolate:
evaluating them outside ``[0, L]`` raises, and :class:`varact.guidance.VirtualTarget` decides
explicitly what happens at the end (stop, hold or error).
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.optimize import minimize_scalar

from varact._validation import as_finite_array, as_finite_float
from varact.errors import ValidationError

__all__ = ["Path", "PathPoint", "PathSamples"]

#: relative tolerance (of the length) within which an open path accepts s slightly out of range
_RANGE_TOLERANCE = 1e-9


def lap_and_local(s: float, length: float) -> tuple[int, float]:
    """``(laps, local)`` with ``s = laps * length + local`` [m] and ``0 <= local < length``.

    The wrap of a closed path (its heading continues by ``laps`` full turns); a ``local`` that
    rounds up to ``length`` at the wrap counts as the next lap.
    """
    laps = math.floor(s / length)
    local = s - laps * length
    if local >= length:  # rounding at the wrap
        local -= length
        laps += 1
    return laps, local


class PathPoint(NamedTuple):
    """One evaluation of a path at arc length ``s``.

    Attributes
    ----------
    s
        Arc length asked for [m] (unwrapped for closed paths).
    x, y
        Point on the path [m].
    heading
        Tangent heading ``theta_c`` [rad], continuous and unwrapped along the path.
    curvature
        Signed curvature ``kappa`` [1/m], positive turning left.
    curvature_rate
        ``dkappa/ds`` [1/m^2].
    """

    s: float
    x: float
    y: float
    heading: float
    curvature: float
    curvature_rate: float


class PathSamples(NamedTuple):
    """Vectorised evaluation of a path at several arc lengths (arrays of the same shape)."""

    s: NDArray[np.float64]
    x: NDArray[np.float64]
    y: NDArray[np.float64]
    heading: NDArray[np.float64]
    curvature: NDArray[np.float64]
    curvature_rate: NDArray[np.float64]


class Path(ABC):
    """A planar path parametrised by arc length.

    Subclasses set :attr:`length` and :attr:`closed` and implement :meth:`_local`, the
    evaluation for ``0 <= s <= length``; this class does range handling, lap counting and the
    conveniences (vectorised evaluation, closest point).
    """

    #: total arc length [m]
    length: float
    #: whether the path ends where it starts, with the same tangent (s wraps)
    closed: bool

    # -- to implement -------------------------------------------------------------------------
    @abstractmethod
    def _local(self, s: float) -> tuple[float, float, float, float, float]:
        """Return ``(x, y, heading, curvature, curvature_rate)`` for ``0 <= s <= length``."""

    # -- evaluation ---------------------------------------------------------------------------
    @property
    def total_turn(self) -> float:
        """``theta_c(L) - theta_c(0)`` [rad]: a multiple of 2 pi for a closed path."""
        return self._local(self.length)[2] - self._local(0.0)[2]

    def evaluate(self, s: float) -> PathPoint:
        """Evaluate the path at arc length ``s`` [m].

        Closed paths accept any ``s`` (wrapped, heading continued across laps). Open paths
        accept ``0 <= s <= length`` (with a relative tolerance of 1e-9 of the length, clamped)
        and raise :class:`~varact.errors.ValidationError` outside: they never extrapolate.
        """
        s = float(s)
        if self.closed:
            return PathPoint(*self._closed_values(s))
        length = self.length
        if not (0.0 <= s <= length):
            tolerance = _RANGE_TOLERANCE * max(length, 1.0)
            if not (-tolerance <= s <= length + tolerance) or not math.isfinite(s):
                raise ValidationError(
                    "s",
                    f"an arc length in [0, {length:.6g}] m on this open path",
                    s,
                    "Open paths do not extrapolate; a VirtualTarget holds s at the ends "
                    "(end='stop', 'hold' or 'error').",
                )
            s = min(max(s, 0.0), length)
        x, y, heading, kappa, dkappa = self._local(s)
        return PathPoint(s, x, y, heading, kappa, dkappa)

    def _closed_values(self, s: float) -> tuple[float, float, float, float, float, float]:
        """``(s, x, y, heading, curvature, curvature_rate)`` of a closed path at any float ``s``.

        What :meth:`evaluate` returns, as a plain tuple (the per-step path of the guidance).
        """
        laps, local = lap_and_local(s, self.length)
        x, y, heading, kappa, dkappa = self._local(local)
        if laps:
            heading += laps * self._turn
        return s, x, y, heading, kappa, dkappa

    @property
    def _turn(self) -> float:
        turn = self.__dict__.get("_cached_turn")
        if turn is None:
            turn = self.total_turn
            self.__dict__["_cached_turn"] = turn
        return turn

    def point(self, s: float) -> NDArray[np.float64]:
        """Return the point ``p(s)`` [m] as an array (2,)."""
        value = self.evaluate(s)
        return np.array([value.x, value.y])

    def heading(self, s: float) -> float:
        """Return the unwrapped tangent heading ``theta_c(s)`` [rad]."""
        return self.evaluate(s).heading

    def curvature(self, s: float) -> float:
        """Return the signed curvature ``kappa(s)`` [1/m]."""
        return self.evaluate(s).curvature

    def curvature_rate(self, s: float) -> float:
        """Return ``dkappa/ds`` [1/m^2]."""
        return self.evaluate(s).curvature_rate

    def sample(self, s: ArrayLike | int = 200) -> PathSamples:
        """Evaluate at several arc lengths: an array of ``s``, or a number of evenly spaced ones.

        Not for the control loop (it loops in Python); for plots and tests.
        """
        if isinstance(s, (int, np.integer)) and not isinstance(s, bool):
            if s < 2:
                raise ValidationError("s", "at least 2 samples", s)
            stations = np.linspace(0.0, self.length, int(s))
        else:
            stations = as_finite_array("s", s)
        flat = stations.ravel()
        values = np.array([self.evaluate(value)[1:] for value in flat]).reshape(flat.size, 5)
        shape = stations.shape
        return PathSamples(
            stations,
            *(values[:, i].reshape(shape) for i in range(5)),
        )

    @property
    def start(self) -> NDArray[np.float64]:
        """First point [m]."""
        return self.point(0.0)

    @property
    def end(self) -> NDArray[np.float64]:
        """Last point [m]."""
        return self.point(self.length)

    # -- closest point ------------------------------------------------------------------------
    def project(self, x: float, y: float, samples: int | None = None) -> float:
        """Return the arc length of the point of the path closest to ``(x, y)`` [m].

        A coarse search over ``samples`` stations (default: about one per metre, 64 to 4000)
        followed by a bounded scalar minimisation around the best station. Meant for choosing
        the initial virtual-target position, not for the control loop.
        """
        px = as_finite_float("x", x)
        py = as_finite_float("y", y)
        count = samples or int(min(max(self.length, 64), 4000))
        stations = np.linspace(0.0, self.length, count + 1)
        points = np.array([self._local(value)[:2] for value in stations])
        distances = np.hypot(points[:, 0] - px, points[:, 1] - py)
        best = int(np.argmin(distances))
        step = self.length / count
        low = max(stations[best] - step, 0.0)
        high = min(stations[best] + step, self.length)

        def squared(value: float) -> float:
            point = self._local(value)
            return (point[0] - px) ** 2 + (point[1] - py) ** 2

        result = minimize_scalar(squared, bounds=(low, high), method="bounded",
                                 options={"xatol": 1e-10 * max(self.length, 1.0)})
        value = float(result.x)
        if squared(value) > distances[best] ** 2:
            value = float(stations[best])
        if self.closed and value >= self.length:
            value -= self.length
        return value
