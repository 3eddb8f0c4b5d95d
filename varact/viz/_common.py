"""Helpers shared by the figure modules: argument normalisation, columns, event lines."""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from typing import Any

import numpy as np
from matplotlib.axes import Axes
from numpy.typing import NDArray

from varact.errors import ValidationError
from varact.sim.columns import efficiency_column, thrust_column
from varact.sim.result import SimEvent, SimulationResult
from varact.viz.style import EVENT_STYLES

__all__ = [
    "DEFAULT_EVENT_KINDS",
    "as_results",
    "collect_events",
    "column",
    "default_title",
    "efficiency_array",
    "coincident_groups",
    "efficiency_change",
    "event_label",
    "event_label_rows",
    "force_unit",
    "mark_events",
    "note_coincident",
    "result_labels",
    "set_title_above_events",
    "thrust_array",
    "thruster_name",
]

#: the events drawn as vertical lines by default (fallbacks can happen at every step)
DEFAULT_EVENT_KINDS = ("fault", "law-switch", "cannot-follow", "path-end", "diverged")


def as_results(results: SimulationResult | Iterable[SimulationResult],
               name: str = "results") -> list[SimulationResult]:
    """Return ``results`` as a non-empty list (a single result becomes a list of one)."""
    if hasattr(results, "timeseries"):
        return [results]  # type: ignore[list-item]
    try:
        items = list(results)  # type: ignore[arg-type]
    except TypeError:
        raise ValidationError(name, "a SimulationResult or a sequence of them",
                              results) from None
    if not items:
        raise ValidationError(name, "at least one SimulationResult", "an empty sequence")
    for index, item in enumerate(items):
        if not hasattr(item, "timeseries"):
            raise ValidationError(f"{name}[{index}]", "a SimulationResult", item)
    return items


def result_labels(results: Sequence[SimulationResult]) -> list[str]:
    """Legend labels: the allocator names, made unique with the result labels if needed."""
    names = [str(result.allocator) for result in results]
    labels = []
    for index, (name, result) in enumerate(zip(names, results, strict=True)):
        if names.count(name) > 1:
            extra = result.label if result.label else f"#{index + 1}"
            name = f"{name} ({extra})"
        labels.append(name)
    return labels


def column(result: SimulationResult, name: str) -> NDArray[np.float64]:
    """Return a time-series column as a float array, with a clear error if it is missing."""
    frame = result.timeseries
    if name not in frame.columns:
        raise ValidationError(f"timeseries[{name!r}]", f"a column {name!r} in the result",
                              f"columns {list(frame.columns)[:12]}...")
    return frame[name].to_numpy(dtype=float)


def collect_events(results: Sequence[SimulationResult],
                   kinds: Sequence[str] = DEFAULT_EVENT_KINDS) -> list[SimEvent]:
    """The events of the given kinds of all results, duplicates (same time/kind/text) once."""
    seen: set[tuple[float, str, str]] = set()
    events = []
    for result in results:
        for event in result.events:
            key = (round(float(event.time), 9), event.kind, event.description)
            if event.kind in kinds and key not in seen:
                seen.add(key)
                events.append(event)
    return sorted(events, key=lambda event: event.time)


def thruster_name(vehicle: Any, index: int) -> str:
    """The name of thruster ``index``: its own name, else ``T1`` ... ``Tn`` (1-based)."""
    names = getattr(vehicle, "thruster_names", None)
    if names is not None and 0 <= index < len(names):
        return str(names[index])
    return f"T{index + 1}"


def efficiency_change(event: SimEvent, result: SimulationResult | None) -> int:
    """+1 if the efficiency of the event's thruster rises after it (a recovery), -1 if it falls.

    Read from the result's recorded efficiency (:meth:`SimulationResult.efficiency_change`).
    With no result, or no efficiency column, a recorded ``value`` above 0.999 of a step counts
    as a recovery.
    """
    data = event.data or {}
    thruster = data.get("thruster")
    if not isinstance(thruster, (int, np.integer)) or isinstance(thruster, bool):
        return 0
    if result is None or efficiency_column(int(thruster)) not in result.timeseries.columns:
        value = data.get("value")
        return 1 if isinstance(value, (int, float)) and value >= 0.999 else 0
    return result.efficiency_change(event)


def event_label(event: SimEvent, vehicle: Any = None,
                result: SimulationResult | None = None) -> str:
    """A short label for an event line, e.g. ``"fault T2"``, ``"recovery T2"``, ``"law C'"``.

    Thrusters are named as everywhere else (:func:`thruster_name`); a thruster whose
    efficiency rises again (read from ``result`` when given) is a ``"recovery"``, not a
    fault; a switch to no law at all reads ``"cannot follow"``.
    """
    style = EVENT_STYLES.get(event.kind)
    short = style.short if style else event.kind
    data = event.data or {}
    thruster = data.get("thruster")
    if isinstance(thruster, (int, np.integer)) and not isinstance(thruster, bool):
        if event.kind == "fault" and efficiency_change(event, result) > 0:
            short = "recovery"
        return f"{short} {thruster_name(vehicle, int(thruster))}"
    target = data.get("to")
    if event.kind == "cannot-follow":
        return short
    if isinstance(target, str) and target and target != "none":
        return f"{short} {target}"
    return short


#: font size [pt] of the event labels
EVENT_FONT_SIZE = 7.0
#: height [pt] of one row of event labels
EVENT_ROW_HEIGHT = 9.5
#: rows of event labels at most (further events go back to the first row)
EVENT_ROWS = 4


def _label_width_fraction(text: str, ax: Axes) -> float:
    """Estimated width of a label as a fraction of the width of ``ax`` (before layout)."""
    fig = ax.figure
    width_in = fig.get_figwidth() * ax.get_position().width
    text_in = 0.62 * EVENT_FONT_SIZE * len(text) / 72.0
    return text_in / max(width_in, 1e-6)


def _event_rows(positions: Sequence[float], widths: Sequence[float]) -> list[int]:
    """Greedy rows: a label goes on the first row where it clears the labels already there."""
    occupied: list[list[tuple[float, float]]] = [[] for _ in range(EVENT_ROWS)]
    rows = []
    for x, w in zip(positions, widths, strict=True):
        span = (x - 0.5 * w - 0.01, x + 0.5 * w + 0.01)
        for row, spans in enumerate(occupied):
            if all(span[1] <= a or span[0] >= b for a, b in spans):
                spans.append(span)
                rows.append(row)
                break
        else:
            rows.append(len(rows) % EVENT_ROWS)
    return rows


def mark_events(axes: Sequence[Axes], events: Sequence[SimEvent], vehicle: Any = None,
                label_axes: Axes | None = None,
                result: SimulationResult | None = None) -> list[Any]:
    """Draw each event as a vertical line on every axes, labelled on ``label_axes``.

    The labels sit just above the top of ``label_axes`` (default: the first axes), on as
    many rows (each :data:`EVENT_ROW_HEIGHT` points high) as needed for labels not to
    overlap; a label near the left or right edge is aligned so that it stays inside the
    axes' width. The axes records the number of rows used (:func:`event_label_rows`) so its
    title can be lifted above them. Returns the line artists.
    """
    lines: list[Any] = []
    if not axes:
        return lines
    label_axes = axes[0] if label_axes is None else label_axes
    low, high = label_axes.get_xlim()
    for event in events:
        low, high = min(low, event.time), max(high, event.time)
    span = high - low if high > low else 1.0
    texts = [event_label(event, vehicle, result) for event in events]
    positions = [(event.time - low) / span for event in events]
    widths = [_label_width_fraction(text, label_axes) for text in texts]
    rows = _event_rows(positions, widths)
    for event, text, x, w, row in zip(events, texts, positions, widths, rows, strict=True):
        style = EVENT_STYLES.get(event.kind)
        color, linestyle = (style.color, style.linestyle) if style else ("k", ":")
        for ax in axes:
            line = ax.axvline(event.time, color=color, linestyle=linestyle, linewidth=1.0,
                              alpha=0.8, zorder=1)
            line.set_gid(f"event-{event.kind}")
            lines.append(line)
        ha = "right" if x + 0.5 * w > 0.98 else ("left" if x - 0.5 * w < 0.02 else "center")
        label_axes.annotate(text, xy=(event.time, 1.0), xycoords=label_axes.get_xaxis_transform(),
                            xytext=(0.0, 2.0 + EVENT_ROW_HEIGHT * row),
                            textcoords="offset points", color=color, fontsize=EVENT_FONT_SIZE,
                            ha=ha, va="bottom", annotation_clip=False,
                            gid=f"event-label-{event.kind}")
    used = max(rows) + 1 if rows else 0
    label_axes._varact_event_rows = max(getattr(label_axes, "_varact_event_rows", 0), used)
    return lines


def event_label_rows(ax: Axes) -> int:
    """Rows of event labels :func:`mark_events` put above ``ax`` (0 if none)."""
    return int(getattr(ax, "_varact_event_rows", 0))


def set_title_above_events(ax: Axes, title: str) -> None:
    """Set the axes title, lifted above the event labels drawn on ``ax``."""
    ax.set_title(title, pad=6.0 + EVENT_ROW_HEIGHT * event_label_rows(ax))


def coincident_groups(curves: Sequence[NDArray[np.float64]], labels: Sequence[str],
                      tolerance: float = 1.0e-3) -> list[list[str]]:
    """Groups (two or more) of results whose curves coincide to ``tolerance`` of their range.

    Curves coincide when they have the same length and differ nowhere by more than
    ``tolerance`` times the largest finite range of all the curves (NaNs must match).
    """
    finite = [c[np.isfinite(c)] for c in curves]
    ranges = [float(np.ptp(c)) for c in finite if c.size]
    scale = max(ranges, default=0.0) or 1.0
    groups: list[list[int]] = []
    for i, curve in enumerate(curves):
        for group in groups:
            other = curves[group[0]]
            if other.shape == curve.shape and np.array_equal(
                    np.isnan(other), np.isnan(curve)) and np.allclose(
                    np.nan_to_num(other), np.nan_to_num(curve), rtol=0.0,
                    atol=tolerance * scale):
                group.append(i)
                break
        else:
            groups.append([i])
    return [[labels[i] for i in group] for group in groups if len(group) > 1]


def note_coincident(ax: Axes, groups: Sequence[Sequence[str]], outside: bool = False) -> Any:
    """Write "a and b coincide" on ``ax`` (``None`` if no group), one line per group.

    Inside the lower left corner, or with ``outside`` beside the axes' lower right corner
    (where a legend placed outside on the right leaves room).
    """
    if not groups:
        return None
    text = "\n".join(", ".join(group[:-1]) + f" and {group[-1]} coincide" for group in groups)
    x, ha = (1.005, "left") if outside else (0.01, "left")
    return ax.text(x, 0.02, text, transform=ax.transAxes, fontsize=7, color="0.25",
                   ha=ha, va="bottom", gid="coincide-note",
                   bbox={"boxstyle": "round,pad=0.2", "facecolor": "white", "alpha": 0.8,
                         "linewidth": 0})


def force_unit(vehicle: Any) -> tuple[float, str]:
    """Return ``(scale, unit)`` for forces: kN above 10 kN limits, otherwise N."""
    largest = max(float(np.max(np.abs(vehicle.lower))), float(np.max(np.abs(vehicle.upper))))
    if math.isfinite(largest) and largest >= 1.0e4:
        return 1.0e-3, "kN"
    return 1.0, "N"


def default_title(results: Sequence[SimulationResult]) -> str:
    """``"label (allocator)"`` for one result, the first non-empty label for several."""
    label = next((str(r.label) for r in results if r.label), "")
    if len(results) == 1:
        return f"{label} ({results[0].allocator})" if label else str(results[0].allocator)
    return label


def thrust_array(result: SimulationResult, effective: bool) -> NDArray[np.float64]:
    """Thrust per step and thruster (steps, n) [N], times the efficiency if ``effective``."""
    frame = result.timeseries
    n = result.vehicle.n_thrusters
    columns = [frame[thrust_column(i)].to_numpy(dtype=float) if thrust_column(i) in frame
               else np.zeros(len(frame)) for i in range(n)]
    thrust = np.column_stack(columns) if n else np.zeros((len(frame), 0))
    return thrust * efficiency_array(result) if effective else thrust


def efficiency_array(result: SimulationResult) -> NDArray[np.float64]:
    """True efficiency per step and thruster (steps, n) (ones where not recorded)."""
    frame = result.timeseries
    n = result.vehicle.n_thrusters
    columns = [frame[efficiency_column(i)].to_numpy(dtype=float)
               if efficiency_column(i) in frame else np.ones(len(frame)) for i in range(n)]
    return np.column_stack(columns) if n else np.zeros((len(frame), 0))
