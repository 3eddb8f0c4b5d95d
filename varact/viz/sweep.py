"""Figures of a sweep's result store: a metric against one or two swept parameters.

- :func:`plot_sweep_lines`: per allocator, the metric's mean against one parameter, with the
  band between the 10th and 90th percentiles of the runs at each value (the spread over the
  other swept parameters and random draws).
- :func:`plot_sweep_map`: per allocator, a heat map of the metric's mean over two parameters.
- :func:`save_sweep_figures`: both, for each metric, as PNG files next to the store.

A parameter with more than :data:`BINS` distinct values (a random sweep) is cut into
equal-width bins first (about the square root of the number of values, 3 to :data:`BINS`).
Only the runs whose status is ``"ok"`` are drawn.
"""

from __future__ import annotations

import math
import os
import re
from collections.abc import Sequence
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from varact.errors import ValidationError
from varact.sim.summary import SUMMARY_METRICS
from varact.viz.save import save_figure
from varact.viz.style import result_color

__all__ = ["BINS", "plot_sweep_lines", "plot_sweep_map", "save_sweep_figures",
           "sweep_axes"]

#: a parameter with more distinct values than this is binned (into at most this many bins)
BINS = 10
#: percentiles of the spread band
BAND = (10, 90)


def _label(metric: str) -> str:
    return SUMMARY_METRICS.get(metric, metric.replace("_", " "))


def _numeric(frame: pd.DataFrame, name: str) -> bool:
    return name in frame.columns and pd.api.types.is_numeric_dtype(frame[name]) \
        and not pd.api.types.is_bool_dtype(frame[name])


def _check(frame: pd.DataFrame, metric: str, parameters: Sequence[str], by: str) -> pd.DataFrame:
    for name, what in [(metric, "metric"), *[(p, "parameter") for p in parameters]]:
        if not _numeric(frame, name):
            raise ValidationError(what, "a numeric column of the store: " + ", ".join(
                c for c in frame.columns if _numeric(frame, c)), name)
    if by not in frame.columns:
        raise ValidationError("by", "a column of the store", by)
    ok = frame[frame["status"] == "ok"] if "status" in frame.columns else frame
    if ok.empty:
        raise ValidationError("frame", "at least one completed run", "none")
    return ok


def _levels(values: pd.Series) -> tuple[pd.Series, np.ndarray]:
    """Each run's level (its value, or its bin centre) and the sorted levels."""
    distinct = np.unique(values.to_numpy(dtype=float))
    if len(distinct) <= BINS:
        return values.astype(float), distinct
    bins = min(BINS, max(3, round(math.sqrt(len(distinct)))))
    edges = np.linspace(distinct[0], distinct[-1], bins + 1)
    centres = (edges[:-1] + edges[1:]) / 2
    index = np.clip(np.searchsorted(edges, values.to_numpy(dtype=float), side="right") - 1,
                    0, bins - 1)
    return pd.Series(centres[index], index=values.index), centres


def plot_sweep_lines(frame: pd.DataFrame, metric: str, x: str, by: str = "allocator",
                     ax: plt.Axes | None = None) -> Figure:
    """Mean of ``metric`` against parameter ``x``, one line (and spread band) per ``by``.

    Parameters
    ----------
    frame
        A result store (:func:`varact.sim.store.load_store`).
    metric, x
        Column names: the metric and the swept parameter.
    by
        Column that gives one line each (default the allocator).
    ax
        Axes to draw on (default a new figure).
    """
    ok = _check(frame, metric, [x], by)
    fig, ax = (plt.subplots(figsize=(7, 4.2), layout="constrained") if ax is None
               else (ax.figure, ax))
    level, _ = _levels(ok[x])
    for i, (name, group) in enumerate(ok.groupby(by, sort=False)):
        stats = group[metric].groupby(level[group.index]).agg(
            mean="mean", low=lambda v: np.nanpercentile(v, BAND[0]) if v.notna().any()
            else np.nan, high=lambda v: np.nanpercentile(v, BAND[1]) if v.notna().any()
            else np.nan, runs="count")
        color = result_color(i)
        ax.plot(stats.index, stats["mean"], marker="o", color=color,
                label=f"{name} ({int(stats['runs'].sum())} runs)")
        ax.fill_between(stats.index, stats["low"], stats["high"], color=color, alpha=0.18,
                        linewidth=0)
    ax.set_xlabel(x)
    ax.set_ylabel(_label(metric))
    ax.set_title(f"{_label(metric)} against {x}: mean, {BAND[0]}-{BAND[1]} % band")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize="small")
    return fig


def plot_sweep_map(frame: pd.DataFrame, metric: str, x: str, y: str,
                   by: str = "allocator") -> Figure:
    """Heat map of the mean of ``metric`` over parameters ``x`` and ``y``, one per ``by``.

    The colour scale is shared by the panels; a cell with no completed run is blank.
    """
    ok = _check(frame, metric, [x, y], by)
    x_level, x_values = _levels(ok[x])
    y_level, y_values = _levels(ok[y])
    groups = list(ok.groupby(by, sort=False))
    grids = []
    for _, group in groups:
        mean = group[metric].groupby([y_level[group.index], x_level[group.index]]).mean()
        grid = mean.unstack().reindex(index=y_values, columns=x_values)
        grids.append(grid.to_numpy(dtype=float))
    finite = np.concatenate([g[np.isfinite(g)] for g in grids]) if grids else np.array([])
    low, high = (float(finite.min()), float(finite.max())) if finite.size else (0.0, 1.0)
    if high <= low:
        high = low + (abs(low) or 1.0) * 1e-6
    fig, axes = plt.subplots(1, len(groups), figsize=(3.6 * len(groups) + 1.2, 4.0),
                             squeeze=False, sharey=True, layout="constrained")
    image = None
    for ax, (name, _), grid in zip(axes[0], groups, grids, strict=True):
        image = ax.imshow(grid, origin="lower", aspect="auto", vmin=low, vmax=high,
                          cmap="viridis", interpolation="nearest")
        ax.set_xticks(range(len(x_values)), [f"{v:.3g}" for v in x_values], rotation=45,
                      fontsize="small")
        ax.set_yticks(range(len(y_values)), [f"{v:.3g}" for v in y_values], fontsize="small")
        ax.set_title(str(name))
        ax.set_xlabel(x)
    axes[0][0].set_ylabel(y)
    fig.colorbar(image, ax=list(axes[0]), label=f"mean {_label(metric)}")
    fig.suptitle(f"{_label(metric)} over {x} and {y}")
    return fig


def sweep_axes(frame: pd.DataFrame, parameters: Sequence[str]) -> list[str]:
    """The swept parameters that can be an axis: numeric, with more than one value."""
    return [p for p in parameters if _numeric(frame, p) and frame[p].nunique() > 1]


def _slug(text: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.-]+", "-", text).strip("-.")


def save_sweep_figures(frame: pd.DataFrame, out: str | os.PathLike,
                       parameters: Sequence[str], metrics: Sequence[str],
                       dpi: int = 110) -> list[Path]:
    """Write the figures of each numeric metric as PNG files into ``out``.

    ``sweep-METRIC.png``: lines against the first swept numeric parameter;
    ``sweep-METRIC-map.png``: heat map over the first two.

    Returns
    -------
    list of Path
        The files written (none when no swept parameter is numeric).
    """
    ok = frame[frame["status"] == "ok"]
    axes = sweep_axes(ok, parameters)
    if not axes or ok.empty:
        return []
    written = []
    for metric in metrics:
        if not _numeric(ok, metric) or ok[metric].isna().all():
            continue
        name = _slug(metric)
        written.append(save_figure(plot_sweep_lines(ok, metric, axes[0]),
                                   Path(out) / f"sweep-{name}.png", dpi=dpi))
        if len(axes) > 1:
            written.append(save_figure(plot_sweep_map(ok, metric, axes[0], axes[1]),
                                       Path(out) / f"sweep-{name}-map.png", dpi=dpi))
    return written
