"""The force figure: commanded and produced force per thruster, limits and dead zones."""

from __future__ import annotations

from collections.abc import Sequence

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.lines import Line2D

from varact.errors import ValidationError
from varact.sim.columns import command_column, thrust_column
from varact.sim.result import SimulationResult
from varact.viz._common import (
    as_results,
    coincident_groups,
    collect_events,
    column,
    default_title,
    force_unit,
    mark_events,
    note_coincident,
    result_labels,
)
from varact.viz.style import (
    DEAD_ZONE_SHADE,
    LABELS,
    LIMIT_SHADE,
    result_style,
    thruster_color,
)

__all__ = ["plot_forces"]


def _y_range(values: list[np.ndarray], lower: float, upper: float) -> tuple[float, float]:
    """A y range holding the limits and the finite data, with a margin for the bands."""
    finite = [v[np.isfinite(v)] for v in values]
    low = min([lower, *(float(v.min()) for v in finite if v.size)])
    high = max([upper, *(float(v.max()) for v in finite if v.size)])
    margin = 0.12 * (high - low) if high > low else 1.0
    return low - margin, high + margin


def plot_forces(
    results: SimulationResult | Sequence[SimulationResult],
    axes: Sequence[Axes] | None = None,
    *,
    show_commands: bool = True,
    event_kinds: Sequence[str] = ("fault", "law-switch", "cannot-follow", "diverged"),
    title: str | None = None,
) -> Figure:
    """Plot, per thruster, the commanded and produced force against time.

    The saturation limits (``vehicle.lower``/``upper``) bound red shaded out-of-range
    bands, so a command beyond a limit (an unconstrained allocator) shows inside red; the
    dead zone (``vehicle.dead_zones``) is shaded grey around 0. Events are vertical lines.

    Parameters
    ----------
    results
        One result (thruster colours: produced solid, commanded dashed) or several with the
        same number of thrusters (overlay: one colour per allocator, legend naming it).
        The limits drawn are those of the first result's vehicle.
    axes
        One axes per thruster (default: a new figure with a shared time axis).
    show_commands
        Also draw the commanded force (``command_<i>``) dashed.
    event_kinds
        Kinds of events drawn as labelled vertical lines.
    title
        Figure title (default: the label, with the allocator for a single result).

    Returns
    -------
    matplotlib.figure.Figure
    """
    items = as_results(results)
    vehicle = items[0].vehicle
    n = vehicle.n_thrusters
    for index, result in enumerate(items):
        if result.vehicle.n_thrusters != n:
            raise ValidationError(f"results[{index}]", f"a vehicle with {n} thrusters "
                                  "(overlaid force figures need the same thrusters)",
                                  f"{result.vehicle.n_thrusters} thrusters")
    if axes is None:
        fig, created = plt.subplots(n, 1, sharex=True, squeeze=False, layout="constrained",
                                    figsize=(8.0, 1.2 + 1.9 * n))
        axes = list(created[:, 0])
    else:
        axes = list(axes)
        if len(axes) != n:
            raise ValidationError("axes", f"{n} axes (one per thruster)", len(axes))
        fig = axes[0].figure
    scale, unit = force_unit(vehicle)
    labels = result_labels(items)
    overlay = len(items) > 1
    names = vehicle.thruster_names
    for i, ax in enumerate(axes):
        lower, upper = float(vehicle.lower[i]) * scale, float(vehicle.upper[i]) * scale
        zone = float(vehicle.dead_zones[i]) * scale
        drawn = []
        for index, result in enumerate(items):
            t = column(result, "t")
            style = result_style(index, t.size, len(items)) if overlay else {
                "color": thruster_color(i)}
            color = style["color"]
            produced = column(result, thrust_column(i)) * scale
            ax.plot(t, produced, linewidth=1.4, gid="produced",
                    label=labels[index] if overlay else "produced", **style)
            drawn.append(produced)
            if show_commands:
                commanded = column(result, command_column(i)) * scale
                ax.plot(t, commanded, color=color, linewidth=1.0, linestyle="--",
                        alpha=0.85, gid="commanded")
                drawn.append(commanded)
        bottom, top = _y_range(drawn, lower, upper)
        ax.axhspan(upper, top, color=LIMIT_SHADE, alpha=0.12, linewidth=0, gid="limit-band")
        ax.axhspan(bottom, lower, color=LIMIT_SHADE, alpha=0.12, linewidth=0,
                   gid="limit-band")
        for limit in (lower, upper):
            ax.axhline(limit, color=LIMIT_SHADE, linewidth=0.8, alpha=0.7)
        if zone > 0:
            ax.axhspan(-zone, zone, color=DEAD_ZONE_SHADE, alpha=0.25, linewidth=0,
                       gid="dead-zone")
        ax.axhline(0.0, color="0.5", linewidth=0.5)
        ax.set_ylim(bottom, top)
        ax.set_ylabel(f"{names[i]}\n" + LABELS["force"].format(unit=unit))
        info = f"{names[i]}: limits [{lower:g}, {upper:g}] {unit}"
        if zone > 0:
            info += f", dead zone ±{zone:g} {unit}"
        ax.text(0.005, 0.97, info, transform=ax.transAxes, fontsize=7, va="top", ha="left",
                color="0.25")
        ax.grid(True, linewidth=0.4, alpha=0.5)
    axes[-1].set_xlabel(LABELS["t"])
    mark_events(axes, collect_events(items, event_kinds), vehicle, result=items[0])
    if overlay:
        for i, ax in enumerate(axes):
            note_coincident(ax, coincident_groups(
                [column(result, thrust_column(i)) for result in items], labels))
    handles = [Line2D([], [], color="0.2", linewidth=1.4, label="produced")]
    if show_commands:
        handles.append(Line2D([], [], color="0.2", linewidth=1.0, linestyle="--",
                              label="commanded"))
    if overlay:
        handles += [Line2D([], [], linewidth=1.4, label=label,
                           **{key: value for key, value in result_style(k, 0, len(items))
                              .items() if key != "markevery"})
                    for k, label in enumerate(labels)]
    # outside the axes, so the legend never hides a force
    axes[0].legend(handles=handles, loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=7,
                   borderaxespad=0.0)
    if title is None:
        title = default_title(items)
    if title:
        fig.suptitle(title)
    return fig
