"""The efficiency figure: d_i(t) per thruster, and the controller's estimate where it differs."""

from __future__ import annotations

from collections.abc import Sequence

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from varact.sim.columns import efficiency_column, estimate_column
from varact.sim.result import SimulationResult
from varact.viz._common import (
    as_results,
    collect_events,
    column,
    mark_events,
    set_title_above_events,
)
from varact.viz.style import LABELS, thruster_color

__all__ = ["plot_efficiencies"]

#: largest vertical shift of a curve (keeps coincident curves visible)
_SPREAD = 0.006


def plot_efficiencies(
    result: SimulationResult,
    ax: Axes | None = None,
    *,
    event_kinds: Sequence[str] = ("fault", "law-switch", "cannot-follow"),
    title: str | None = None,
) -> Figure:
    """Plot the true efficiency d_i(t) of every thruster (and the estimate, dashed).

    The estimate (``estimate_<i>``, what the controller assumed) is drawn only for the
    thrusters where it differs from the true efficiency somewhere in the run. Thruster
    curves are drawn shifted by at most +-0.006 (evenly spread, first thruster lowest) so
    that coincident curves (e.g. all at 1) stay distinguishable.

    Parameters
    ----------
    result
        A :class:`~varact.sim.result.SimulationResult` (a sequence: its first result).
    ax
        Axes to draw on (default: a new figure).
    event_kinds
        Kinds of events drawn as labelled vertical lines.
    title
        Axes title (default: "thruster efficiency" and the run's label; never the
        allocator, since the efficiency is an input of the run).

    Returns
    -------
    matplotlib.figure.Figure
    """
    item = as_results(result, "result")[0]
    if ax is None:
        fig, ax = plt.subplots(figsize=(8.0, 3.6), layout="constrained")
    else:
        fig = ax.figure
    t = column(item, "t")
    frame = item.timeseries
    names = item.vehicle.thruster_names
    n = item.vehicle.n_thrusters
    # small vertical offsets keep coincident curves (all at 1) distinguishable
    offsets = np.linspace(-_SPREAD, _SPREAD, n) if n > 1 else np.zeros(n)
    for i in range(n):
        color = thruster_color(i)
        true = column(item, efficiency_column(i))
        ax.plot(t, true + offsets[i], color=color, linewidth=1.6, label=f"{names[i]} d",
                gid="efficiency")
        name = estimate_column(i)
        if name in frame.columns:
            estimate = frame[name].to_numpy(dtype=float)
            if not np.allclose(estimate, true, equal_nan=True):
                ax.plot(t, estimate + offsets[i], color=color, linewidth=1.2, linestyle="--",
                        label=f"{names[i]} estimate", gid="estimate")
    ax.set_ylim(-0.06, 1.08)
    ax.set_xlabel(LABELS["t"])
    ax.set_ylabel(LABELS["efficiency"])
    ax.grid(True, linewidth=0.4, alpha=0.5)
    mark_events([ax], collect_events([item], event_kinds), item.vehicle, result=item)
    ax.legend(loc="lower left", fontsize=8, ncol=min(n, 4))
    if title is None:
        # the efficiency is an input of the run: the title names the scenario, not the
        # allocator that happened to be drawn
        title = f"thruster efficiency: {item.label}" if item.label else "thruster efficiency"
    if title:
        set_title_above_events(ax, title)
    return fig
