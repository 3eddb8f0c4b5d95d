"""The allocation-time figure: a step histogram per allocator, median and p99 marked."""

from __future__ import annotations

from collections.abc import Sequence

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.lines import Line2D

from varact.sim.result import SimulationResult
from varact.viz._common import as_results, default_title, result_labels
from varact.viz.style import LABELS, result_style

__all__ = ["allocation_times_us", "plot_allocation_times"]

#: above this max/min ratio the histogram uses a logarithmic time axis
_LOG_RATIO = 20.0


def _format_us(value: float) -> str:
    """``42.3`` or ``1234`` (no exponent notation)."""
    return f"{value:.0f}" if value >= 100 else f"{value:.3g}"


def allocation_times_us(result: SimulationResult) -> np.ndarray:
    """The finite, positive allocation times of a run [µs] (empty if not recorded)."""
    frame = result.timeseries
    if "alloc_time" not in frame.columns:
        return np.empty(0)
    values = frame["alloc_time"].to_numpy(dtype=float) * 1.0e6
    return values[np.isfinite(values) & (values > 0)]


def plot_allocation_times(
    results: SimulationResult | Sequence[SimulationResult],
    ax: Axes | None = None,
    *,
    bins: int = 40,
    title: str | None = None,
) -> Figure:
    """Step histogram of the allocation wall time (``alloc_time``) per allocator [µs].

    Each allocator is one unfilled step outline in its colour and line style, with its
    median (a solid vertical line) and 99th percentile (dotted) in the same colour; the
    legend has one entry per allocator holding both numbers. The time axis is logarithmic
    (and says so) when the times span more than a factor of 20.

    Parameters
    ----------
    results
        One result or several (one histogram each, overlaid).
    ax
        Axes to draw on (default: a new figure).
    bins
        Number of bins (shared by all allocators).
    title
        Axes title (default: the label, with the allocator for a single result).

    Returns
    -------
    matplotlib.figure.Figure
    """
    items = as_results(results)
    if ax is None:
        fig, ax = plt.subplots(figsize=(8.0, 4.0), layout="constrained")
    else:
        fig = ax.figure
    labels = result_labels(items)
    samples = [allocation_times_us(result) for result in items]
    pooled = np.concatenate(samples)
    ax.set_xlabel(LABELS["alloc_time"])
    ax.set_ylabel(LABELS["count"])
    if pooled.size == 0:
        ax.text(0.5, 0.5, "no allocation time recorded", transform=ax.transAxes,
                ha="center", va="center", color="0.4")
    else:
        low, high = float(pooled.min()), float(pooled.max())
        logarithmic = high / low > _LOG_RATIO
        if logarithmic:
            edges = np.geomspace(low, high * 1.0001, bins + 1)
            ax.set_xscale("log")
            ax.set_xlabel(LABELS["alloc_time"] + " (log scale)")
        else:
            pad = 0.5 * (high - low) / bins if high > low else max(0.05 * low, 0.5)
            edges = np.linspace(low - pad, high + pad, bins + 1)
        handles = []
        for index, values in enumerate(samples):
            if values.size == 0:
                continue
            style = result_style(index, 0, len(items))
            color = style["color"]
            linestyle = style.get("linestyle", "-")
            median, p99 = np.percentile(values, [50.0, 99.0])
            label = (f"{labels[index]}: median {_format_us(median)} µs, "
                     f"p99 {_format_us(p99)} µs")
            _, _, patches = ax.hist(values, bins=edges, histtype="step", color=color,
                                    linewidth=1.5, linestyle=linestyle)
            for patch in patches:
                patch.set_gid("histogram")
            ax.axvline(median, color=color, linewidth=1.6, gid="median")
            ax.axvline(p99, color=color, linewidth=1.6, linestyle=":", gid="p99")
            handles.append(Line2D([], [], color=color, linestyle=linestyle, linewidth=1.5,
                                  label=label))
        ax.legend(handles=handles, loc="upper right", fontsize=8,
                  title="solid: median, dotted: p99", title_fontsize=7)
    ax.grid(True, linewidth=0.4, alpha=0.5)
    if title is None:
        title = default_title(items)
    if title:
        ax.set_title(title)
    return fig
