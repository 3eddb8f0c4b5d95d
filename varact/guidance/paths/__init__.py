"""Paths parametrised by arc length.

Lines, arcs and circles, composites, parametric curves and splines; see :class:`Path` for
what every path provides.
"""

from varact.guidance.paths.arc import Arc, Circle
from varact.guidance.paths.base import Path, PathPoint, PathSamples
from varact.guidance.paths.composite import Composite
from varact.guidance.paths.line import Line
from varact.guidance.paths.parametric import Parametric, seed_test_curve
from varact.guidance.paths.spline import Spline

__all__ = [
    "Arc",
    "Circle",
    "Composite",
    "Line",
    "Parametric",
    "Path",
    "PathPoint",
    "PathSamples",
    "Spline",
    "seed_test_curve",
]
