"""The comparison figure: several allocators on one run, before and after a fault.

One figure, one shared time axis: the cross-track error (zoomed on the time after the
fault, logarithmic so that millimetres and metres both read), the heading and the yaw rate,
then the produced forces against their limits as small multiples (one row per thruster,
one column per allocator). The fault is a vertical line on every axes.
"""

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
    thruster_name,
)
from varact.viz.style import LABELS, LIMIT_SHADE, result_style

__all__ = ["plot_comparison"]

#: smallest |y1| drawn on the logarithmic cross-track axis [m]
Y1_FLOOR = 1.0e-4


def _first_fault(results: Sequence[SimulationResult]) -> float | None:
    faults = collect_events(results, ("fault",))
    return float(faults[0].time) if faults else None


def plot_comparison(
    results: Sequence[SimulationResult],
    *,
    fault_time: float | None = None,
    before: float = 5.0,
    title: str | None = None,
) -> Figure:
    """Compare allocators on one scenario: tracking, heading, yaw rate and forces, shared time.

    Parameters
    ----------
    results
        Two or more results of the same scenario (one per allocator), same thrusters.
    fault_time
        Start of the part of interest [s]; default: the first fault event. The time axis
        shows ``[fault_time - before, end]`` (the whole run if there is no fault), so the
        initial approach does not dwarf what happens after the fault.
    before
        Seconds shown before the fault [s].
    title
        Figure title (default: the results' label).

    Returns
    -------
    matplotlib.figure.Figure
        Axes in order: ``|y1|``, heading, yaw rate, then the force panels row by row
        (thruster by thruster, one column per result). Each force panel's title names its
        allocator (top row) and its y label the thruster.
    """
    items = as_results(results)
    n = items[0].vehicle.n_thrusters
    for index, result in enumerate(items):
        if result.vehicle.n_thrusters != n:
            raise ValidationError(f"results[{index}]", f"a vehicle with {n} thrusters",
                                  f"{result.vehicle.n_thrusters} thrusters")
    if before < 0 or not np.isfinite(before):
        raise ValidationError("before", "a finite number of seconds >= 0", before)
    fault = _first_fault(items) if fault_time is None else float(fault_time)
    labels = result_labels(items)
    columns = len(items)
    fig = plt.figure(figsize=(max(8.0, 2.3 * columns), 6.0 + 1.5 * n), layout="constrained")
    grid = fig.add_gridspec(3 + n, columns, height_ratios=[1.3, 1.0, 1.0] + [0.8] * n)
    top = fig.add_subplot(grid[0, :])
    heading = fig.add_subplot(grid[1, :], sharex=top)
    yaw = fig.add_subplot(grid[2, :], sharex=top)
    forces: list[list[Axes]] = []
    for i in range(n):
        row: list[Axes] = []
        for k in range(columns):
            share_y = row[0] if row else None
            row.append(fig.add_subplot(grid[3 + i, k], sharex=top, sharey=share_y))
        forces.append(row)

    t_end = max(float(column(r, "t")[-1]) for r in items if column(r, "t").size)
    start = max(0.0, fault - before) if fault is not None else 0.0
    curves: dict[str, list[np.ndarray]] = {"y1": [], "theta": [], "r": []}
    window_max = Y1_FLOOR
    for index, result in enumerate(items):
        t = column(result, "t")
        style = result_style(index, int(np.count_nonzero(t >= start)), columns)
        shown = t >= start
        y1 = np.abs(column(result, "y1"))
        theta = column(result, "theta_m")
        rate = column(result, "r")
        top.plot(t[shown], np.maximum(y1[shown], Y1_FLOOR), label=labels[index],
                 linewidth=1.4, gid="y1", **style)
        heading.plot(t[shown], theta[shown], linewidth=1.3, gid="heading",
                     **style)
        yaw.plot(t[shown], rate[shown], linewidth=1.3, gid="yaw-rate",
                 **style)
        curves["y1"].append(np.maximum(y1[shown], Y1_FLOOR))
        curves["theta"].append(theta[shown])
        curves["r"].append(rate[shown])
        finite = y1[shown][np.isfinite(y1[shown])]
        if finite.size:
            window_max = max(window_max, float(finite.max()))
    top.set_yscale("log")
    top.set_ylim(0.5 * Y1_FLOOR, 2.0 * window_max)
    top.set_ylabel(f"|y1| [m]\n(log, floor {Y1_FLOOR * 1e3:g} mm)")
    heading.set_ylabel("heading θ [rad]")
    yaw.set_ylabel("yaw rate r [rad/s]")
    curves["y1"] = [np.log10(c) for c in curves["y1"]]  # coincide on the scale drawn
    for ax, key in ((top, "y1"), (heading, "theta"), (yaw, "r")):
        ax.grid(True, linewidth=0.4, alpha=0.5)
        note_coincident(ax, coincident_groups(curves[key], labels), outside=True)
    handles, _ = top.get_legend_handles_labels()
    handles += [Line2D([], [], color="0.3", linewidth=1.2, label="force produced"),
                Line2D([], [], color="0.3", linewidth=0.8, linestyle="--",
                       label="force commanded"),
                Line2D([], [], color=LIMIT_SHADE, linewidth=0.9, label="thrust limit")]
    top.legend(handles=handles, loc="upper left", bbox_to_anchor=(1.005, 1.0), fontsize=8,
               borderaxespad=0.0)

    vehicle = items[0].vehicle
    scale, unit = force_unit(vehicle)
    for i, row in enumerate(forces):
        lower, upper = float(vehicle.lower[i]) * scale, float(vehicle.upper[i]) * scale
        # the scale is the limits' (+50 %): a command far beyond them is noted, not drawn
        # at a scale that flattens every other allocator's forces
        span = upper - lower if upper > lower else 1.0
        bottom, ceiling = lower - 0.5 * span, upper + 0.5 * span
        for k, (ax, result) in enumerate(zip(row, items, strict=True)):
            t = column(result, "t")
            shown = t >= start
            color = result_style(k, 0, 1)["color"]
            produced = column(result, thrust_column(i))[shown] * scale
            commanded = column(result, command_column(i))[shown] * scale
            ax.plot(t[shown], commanded, color=color, linewidth=0.8, linestyle="--",
                    alpha=0.8, gid="commanded")
            ax.plot(t[shown], produced, color=color, linewidth=1.2, gid="produced")
            for limit in (lower, upper):
                ax.axhline(limit, color=LIMIT_SHADE, linewidth=0.9, gid="limit")
            ax.axhspan(upper, ceiling, color=LIMIT_SHADE, alpha=0.10, linewidth=0)
            ax.axhspan(bottom, lower, color=LIMIT_SHADE, alpha=0.10, linewidth=0)
            finite = np.concatenate([produced, commanded])
            finite = finite[np.isfinite(finite)]
            if finite.size and (finite.max() > ceiling or finite.min() < bottom):
                worst = float(finite.max() if finite.max() - ceiling >= bottom - finite.min()
                              else finite.min())
                ax.text(0.03, 0.95, f"off scale: a command reaches {worst:.3g} {unit}",
                        transform=ax.transAxes, fontsize=6.5, va="top", ha="left",
                        color="0.2", gid="off-scale-note",
                        bbox={"boxstyle": "round,pad=0.15", "facecolor": "white",
                              "alpha": 0.8, "linewidth": 0})
            ax.grid(True, linewidth=0.4, alpha=0.5)
            ax.tick_params(labelsize=8)
            if i == 0:
                ax.set_title(labels[k], fontsize=9)
            if k == 0:
                ax.set_ylabel(f"{thruster_name(vehicle, i)} [{unit}]")
            else:
                ax.tick_params(labelleft=False)
            if i < n - 1:
                ax.tick_params(labelbottom=False)
            else:
                ax.set_xlabel(LABELS["t"])
        row[0].set_ylim(bottom, ceiling)
    for ax in (top, heading):
        ax.tick_params(labelbottom=False)
    yaw.set_xlabel(LABELS["t"])
    top.set_xlim(start, t_end)
    events = [e for e in collect_events(items, ("fault",)) if e.time >= start]
    everything = [top, heading, yaw] + [ax for row in forces for ax in row]
    mark_events(everything, events, vehicle, label_axes=top, result=items[0])
    if title is None:
        title = default_title(items)
    if title:
        fig.suptitle(title)
    return fig

