"""Shared colours, line styles and axis labels of the varact figures.

Every axis label carries its unit, so a figure reads without a legend hunt.
"""

from __future__ import annotations

from typing import NamedTuple

__all__ = [
    "DEAD_ZONE_SHADE",
    "EVENT_STYLES",
    "LABELS",
    "LIMIT_SHADE",
    "LOST_COLOR",
    "PATH_COLOR",
    "RESULT_COLORS",
    "THRUSTER_COLORS",
    "EventStyle",
    "RESULT_LINESTYLES",
    "RESULT_MARKERS",
    "result_color",
    "result_style",
    "thruster_color",
]

#: one colour per result (allocator) overlaid on a figure (matplotlib's tab10, reordered)
RESULT_COLORS = ("#1f77b4", "#d62728", "#2ca02c", "#ff7f0e", "#9467bd",
                 "#8c564b", "#e377c2", "#17becf", "#bcbd22", "#7f7f7f")
#: one line style per overlaid result, so that coinciding curves stay distinguishable
RESULT_LINESTYLES = ("-", "--", "-.", ":", (0, (5, 1, 1, 1, 1, 1)), (0, (8, 2)))
#: one marker per overlaid result (drawn sparsely along the curve)
RESULT_MARKERS = ("o", "s", "^", "D", "v", "P", "X", "*", "<", ">")
#: about this many markers along each overlaid curve
MARKERS_PER_CURVE = 8
#: one colour per thruster (force and efficiency figures)
THRUSTER_COLORS = ("#0072b2", "#e69f00", "#009e73", "#cc79a7", "#56b4e9",
                   "#d55e00", "#f0e442", "#000000")
#: the reference path
PATH_COLOR = "#555555"
#: a lost thruster (efficiency 0)
LOST_COLOR = "#b0b0b0"
#: shading of the out-of-range bands and of the dead zone
LIMIT_SHADE = "#d62728"
DEAD_ZONE_SHADE = "#7f7f7f"


class EventStyle(NamedTuple):
    """How one kind of :class:`~varact.sim.result.SimEvent` is drawn."""

    color: str
    linestyle: str
    short: str


#: event kind -> colour, line style and the short label written next to its line
EVENT_STYLES: dict[str, EventStyle] = {
    "fault": EventStyle("#d62728", "-", "fault"),
    "law-switch": EventStyle("#9467bd", "--", "law"),
    "cannot-follow": EventStyle("#000000", "-.", "cannot follow"),
    "fallback": EventStyle("#ff7f0e", ":", "fallback"),
    "path-end": EventStyle("#2ca02c", "--", "path end"),
    "diverged": EventStyle("#000000", "-", "diverged"),
}

#: axis labels, with units
LABELS: dict[str, str] = {
    "t": "time t [s]",
    "x": "x [m]",
    "y": "y [m]",
    "y1": "cross-track error y1 [m]",
    "psi_delta": "psi - delta [rad]",
    "nu": "speed nu [m/s]",
    "force": "force [{unit}]",
    "efficiency": "efficiency d [-]",
    "alloc_time": "allocation time [µs]",
    "count": "control steps [-]",
}


def result_color(index: int) -> str:
    """Colour of the ``index``-th overlaid result."""
    return RESULT_COLORS[index % len(RESULT_COLORS)]


def result_style(index: int, points: int = 0, count: int = 1) -> dict[str, object]:
    """Line keywords for the ``index``-th of ``count`` overlaid results of ``points`` samples.

    Colour, line style and a sparse marker all change with ``index`` (the markers of
    successive results are staggered along the curve), so curves that coincide still show
    which results lie on top of each other. One result alone gets a plain solid line.
    """
    style: dict[str, object] = {"color": result_color(index)}
    if count <= 1:
        return style
    style["linestyle"] = RESULT_LINESTYLES[index % len(RESULT_LINESTYLES)]
    style["marker"] = RESULT_MARKERS[index % len(RESULT_MARKERS)]
    style["markersize"] = 4.5
    style["markerfacecolor"] = "none"
    if points > 0:
        every = max(1, points // MARKERS_PER_CURVE)
        style["markevery"] = (min(points - 1, (index * every) // max(count, 1)), every)
    return style


def thruster_color(index: int) -> str:
    """Colour of thruster ``index``."""
    return THRUSTER_COLORS[index % len(THRUSTER_COLORS)]
