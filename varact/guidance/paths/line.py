"""Straight line segment."""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike

from varact._validation import as_finite_array, as_finite_float, check_positive
from varact.errors import ValidationError
from varact.guidance.paths.base import Path

__all__ = ["Line"]


class Line(Path):
    """The segment from ``start`` to ``end`` [m]: constant heading, zero curvature.

    Parameters
    ----------
    start, end
        End points (2,) [m]; they must differ.
    """

    closed = False

    def __init__(self, start: ArrayLike, end: ArrayLike):
        first = as_finite_array("start", start, (2,))
        last = as_finite_array("end", end, (2,))
        length = math.hypot(last[0] - first[0], last[1] - first[1])
        if length <= 0.0:
            raise ValidationError("end", "a point different from start", last,
                                  "A line needs a positive length.")
        self.x0, self.y0 = float(first[0]), float(first[1])
        self.length = length
        self._heading = math.atan2(last[1] - first[1], last[0] - first[0])
        self._c = math.cos(self._heading)
        self._s = math.sin(self._heading)

    @classmethod
    def from_heading(cls, start: ArrayLike, heading: float, length: float) -> Line:
        """A line leaving ``start`` [m] along ``heading`` [rad] for ``length`` [m].

        The heading is kept as given (not wrapped), which matters when the line is a piece of
        a :class:`Composite` whose heading is unwrapped.
        """
        first = as_finite_array("start", start, (2,))
        angle = as_finite_float("heading", heading)
        size = check_positive("length", length)
        line = cls(first, first + size * np.array([math.cos(angle), math.sin(angle)]))
        line._heading = angle
        line.length = size
        return line

    def _local(self, s: float) -> tuple[float, float, float, float, float]:
        return (self.x0 + s * self._c, self.y0 + s * self._s, self._heading, 0.0, 0.0)

    def __repr__(self) -> str:
        end = self.end
        return f"Line(start=({self.x0:g}, {self.y0:g}), end=({end[0]:g}, {end[1]:g}))"
