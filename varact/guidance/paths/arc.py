"""Circular arc and full circle."""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike

from varact._validation import as_finite_array, as_finite_float, check_positive
from varact.errors import ValidationError
from varact.guidance.paths.base import Path, lap_and_local

__all__ = ["Arc", "Circle"]


class Arc(Path):
    """An arc of a circle, counter-clockwise for a positive sweep.

    Parameters
    ----------
    center
        Centre of the circle (2,) [m].
    radius
        Radius R > 0 [m].
    start_angle
        Polar angle of the first point seen from the centre [rad].
    sweep
        Signed angle swept [rad], non-zero, ``|sweep| <= 2 pi``: positive turns left
        (curvature ``+1/R``), negative turns right (``-1/R``).

    Notes
    -----
    The tangent heading starts at ``start_angle + sign(sweep) pi/2`` and changes linearly,
    ``theta_c(s) = theta_c(0) + s kappa``; curvature is constant, ``dkappa/ds = 0``.
    """

    closed = False

    def __init__(self, center: ArrayLike, radius: float, start_angle: float, sweep: float):
        middle = as_finite_array("center", center, (2,))
        self.radius = check_positive("radius", radius)
        start_angle = as_finite_float("start_angle", start_angle)
        sweep = as_finite_float("sweep", sweep)
        if sweep == 0.0 or abs(sweep) > 2.0 * math.pi * (1.0 + 1e-12):
            raise ValidationError("sweep", "a non-zero angle with |sweep| <= 2 pi [rad]", sweep)
        self.cx, self.cy = float(middle[0]), float(middle[1])
        self.sweep = sweep
        self.direction = 1.0 if sweep > 0 else -1.0
        self.length = self.radius * abs(sweep)
        self._heading0 = start_angle + self.direction * 0.5 * math.pi
        self._kappa = self.direction / self.radius

    @classmethod
    def from_tangent(cls, start: ArrayLike, heading: float, radius: float, sweep: float) -> Arc:
        """The arc leaving ``start`` [m] along ``heading`` [rad], turning ``sweep`` [rad].

        The heading is kept unwrapped as given (useful inside a :class:`Composite`).
        """
        first = as_finite_array("start", start, (2,))
        angle = as_finite_float("heading", heading)
        size = check_positive("radius", radius)
        turn = as_finite_float("sweep", sweep)
        direction = 1.0 if turn > 0 else -1.0
        center = first + direction * size * np.array([-math.sin(angle), math.cos(angle)])
        arc = cls(center, size, angle - direction * 0.5 * math.pi, turn)
        arc._heading0 = angle
        return arc

    def _local(self, s: float) -> tuple[float, float, float, float, float]:
        heading = self._heading0 + s * self._kappa
        polar = heading - self.direction * 0.5 * math.pi
        return (
            self.cx + self.radius * math.cos(polar),
            self.cy + self.radius * math.sin(polar),
            heading,
            self._kappa,
            0.0,
        )

    def __repr__(self) -> str:
        polar = self._heading0 - self.direction * 0.5 * math.pi
        return (f"{type(self).__name__}(center=({self.cx:g}, {self.cy:g}), radius={self.radius:g}, "
                f"start_angle={polar:g}, sweep={self.sweep:g})")


class Circle(Arc):
    """A full circle, a closed path: ``s`` wraps every ``2 pi R``.

    Parameters
    ----------
    center
        Centre (2,) [m].
    radius
        Radius > 0 [m].
    start_angle
        Polar angle of ``s = 0`` seen from the centre [rad] (default 0: the point east of it).
    clockwise
        Direction of travel (default counter-clockwise, curvature ``+1/R``).
    """

    closed = True

    def __init__(self, center: ArrayLike, radius: float, start_angle: float = 0.0,
                 clockwise: bool = False):
        sweep = -2.0 * math.pi if clockwise else 2.0 * math.pi
        super().__init__(center, radius, start_angle, sweep)

    def __init_subclass__(cls, **kwargs: object) -> None:
        super().__init_subclass__(**kwargs)
        # the written-out _closed_values below is this class's _local and total_turn: a
        # subclass that changes either gets the general one back
        if "_closed_values" not in vars(cls) and any(
                name in vars(cls) for name in ("_local", "total_turn", "_turn")):
            cls._closed_values = Path._closed_values  # type: ignore[method-assign]

    def curvature(self, s: float) -> float:
        """Return ``kappa(s) = +-1/R`` [1/m]: what :meth:`evaluate` gives, without the point."""
        cls = type(self)
        if cls._closed_values is not Circle._closed_values or cls.evaluate is not Path.evaluate:
            return super().curvature(s)  # a subclass with its own evaluation
        s = float(s)
        if not math.isfinite(s):
            return self.evaluate(s).curvature  # evaluate's error for nan and inf
        return self._kappa

    @property
    def total_turn(self) -> float:
        """``+-2 pi`` [rad]."""
        return 2.0 * math.pi * self.direction

    def _closed_values(self, s: float) -> tuple[float, float, float, float, float, float]:
        """:meth:`Path._closed_values` with :meth:`Arc._local` written out (the per-step path).

        The same lap counting (:func:`~varact.guidance.paths.base.lap_and_local`) and the
        operations of ``_local`` in their order, so the same floating-point results.
        """
        laps, local = lap_and_local(s, self.length)
        kappa = self._kappa
        heading = self._heading0 + local * kappa
        polar = heading - self.direction * 0.5 * math.pi
        radius = self.radius
        x = self.cx + radius * math.cos(polar)
        y = self.cy + radius * math.sin(polar)
        if laps:
            heading += laps * (2.0 * math.pi * self.direction)
        return s, x, y, heading, kappa, 0.0
