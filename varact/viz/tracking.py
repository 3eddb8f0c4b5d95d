"""The tracking figure: cross-track error, course error and speed against time."""

from __future__ import annotations

from collections.abc import Sequence

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from varact.errors import ValidationError
from varact.sim.result import SimulationResult
from varact.viz._common import (
    DEFAULT_EVENT_KINDS,
    as_results,
    coincident_groups,
    collect_events,
    column,
    default_title,
    mark_events,
    note_coincident,
    result_labels,
)
from varact.viz.style import LABELS, result_style

__all__ = ["plot_tracking"]


def _wrap(angle: np.ndarray) -> np.ndarray:
    """Wrap to (-pi, pi]."""
    return np.pi - np.mod(np.pi - angle, 2.0 * np.pi)


def plot_tracking(
    results: SimulationResult | Sequence[SimulationResult],
    axes: Sequence[Axes] | None = None,
    *,
    event_kinds: Sequence[str] = DEFAULT_EVENT_KINDS,
    title: str | None = None,
) -> Figure:
    """Plot y1 [m], psi - delta [rad] (wrapped) and nu [m/s] against time, stacked.

    Parameters
    ----------
    results
        One result or several (overlaid, each with its own colour, line style and sparse
        markers, legend naming the allocator; a note on an axes names the results whose
        curves coincide there).
    axes
        Three axes to draw on, top to bottom (default: a new figure, shared time axis).
    event_kinds
        Kinds of events drawn as labelled vertical lines (faults, law switches ...).
    title
        Figure title (default: the label, with the allocator for a single result).

    Returns
    -------
    matplotlib.figure.Figure
    """
    items = as_results(results)
    if axes is None:
        fig, created = plt.subplots(3, 1, sharex=True, figsize=(8.0, 7.0), layout="constrained")
        axes = list(created)
    else:
        axes = list(axes)
        if len(axes) != 3:
            raise ValidationError("axes", "three axes (y1, psi - delta, nu)", len(axes))
        fig = axes[0].figure
    labels = result_labels(items)
    drawn: list[list[np.ndarray]] = [[], [], []]
    for index, result in enumerate(items):
        t = column(result, "t")
        style = result_style(index, t.size, len(items))
        psi_delta = _wrap(column(result, "psi") - column(result, "delta"))
        series = (column(result, "y1"), psi_delta, column(result, "nu"))
        for k, (ax, values) in enumerate(zip(axes, series, strict=True)):
            ax.plot(t, values, linewidth=1.3, label=labels[index], **style)
            drawn[k].append(values)
    if len(items) > 1:
        for ax, curves in zip(axes, drawn, strict=True):
            note_coincident(ax, coincident_groups(curves, labels))
    axes[0].axhline(0.0, color="0.5", linewidth=0.6)
    axes[1].axhline(0.0, color="0.5", linewidth=0.6)
    for ax, key in zip(axes, ("y1", "psi_delta", "nu"), strict=True):
        ax.set_ylabel(LABELS[key])
        ax.grid(True, linewidth=0.4, alpha=0.5)
    axes[-1].set_xlabel(LABELS["t"])
    mark_events(axes, collect_events(items, event_kinds), items[0].vehicle, result=items[0])
    if len(items) > 1:
        axes[0].legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8,
                       borderaxespad=0.0)  # outside: never over the curves
    if title is None:
        title = default_title(items)
    if title:
        fig.suptitle(title)
    return fig
