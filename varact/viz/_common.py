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
    "event_label",
    "force_unit",
    "mark_events",
    "result_labels",
    "thrust_array",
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


def event_label(event: SimEvent, vehicle: Any = None) -> str:
    """A short label for an event line, e.g. ``"fault T2"`` or ``"law C'"``."""
    style = EVENT_STYLES.get(event.kind)
    short = style.short if style else event.kind
    data = event.data or {}
    thruster = data.get("thruster")
    if isinstance(thruster, (int, np.integer)) and not isinstance(thruster, bool):
        names = getattr(vehicle, "thruster_names", None)
        if names is not None and 0 <= int(thruster) < len(names):
            return f"{short} {names[int(thruster)]}"
        return f"{short} T{int(thruster)}"
    target = data.get("to")
    if isinstance(target, str):
        return f"{short} {target}"
    return short


def mark_events(axes: Sequence[Axes], events: Sequence[SimEvent], vehicle: Any = None,
                label_axes: Axes | None = None) -> list[Any]:
    """Draw each event as a vertical line on every axes, labelled on ``label_axes``.

    The labels sit just above the top of ``label_axes`` (default: the first axes), on up to
    three staggered rows so that close events stay readable. Returns the line artists.
    """
    lines = []
    if not axes:
        return lines
    label_axes = axes[0] if label_axes is None else label_axes
    for index, event in enumerate(events):
        style = EVENT_STYLES.get(event.kind)
        color, linestyle = (style.color, style.linestyle) if style else ("k", ":")
        for ax in axes:
            line = ax.axvline(event.time, color=color, linestyle=linestyle, linewidth=1.0,
                              alpha=0.8, zorder=1)
            line.set_gid(f"event-{event.kind}")
            lines.append(line)
        label_axes.text(event.time, 1.01 + 0.07 * (index % 3), event_label(event, vehicle),
                        transform=label_axes.get_xaxis_transform(), color=color,
                        fontsize=7, ha="center", va="bottom", clip_on=False,
                        gid=f"event-label-{event.kind}")
    return lines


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
