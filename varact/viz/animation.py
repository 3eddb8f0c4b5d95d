"""An optional GIF animation of the vehicle following the path (needs pillow)."""

from __future__ import annotations

import importlib.util
import os
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.animation import FuncAnimation
from matplotlib.axes import Axes

from varact.errors import ValidationError, VaractError
from varact.sim.output import atomic_write
from varact.sim.result import SimulationResult
from varact.viz._common import (
    as_results,
    column,
    default_title,
    efficiency_array,
    thrust_array,
)
from varact.viz.style import LABELS, PATH_COLOR, result_color
from varact.viz.trajectory import (
    _extent,
    auto_arrow_scale,
    body_scale_for,
    draw_vehicle,
    hull_size,
    pose_thrust_ratios,
)

__all__ = ["MissingDependencyError", "animate", "pillow_available"]


class MissingDependencyError(VaractError, ImportError):
    """An optional package a feature needs is not installed."""


def pillow_available() -> bool:
    """Whether pillow (``PIL``), which matplotlib's GIF writer needs, can be imported."""
    return importlib.util.find_spec("PIL") is not None


def _fix_limits(ax: Axes, x: np.ndarray, y: np.ndarray, margin: float) -> None:
    """Fix equal-aspect limits holding the track, the path and the vehicle at every pose."""
    ax.autoscale_view()
    (x0, x1), (y0, y1) = ax.get_xlim(), ax.get_ylim()
    finite = np.isfinite(x) & np.isfinite(y)
    if finite.any():
        x0, x1 = min(x0, x[finite].min() - margin), max(x1, x[finite].max() + margin)
        y0, y1 = min(y0, y[finite].min() - margin), max(y1, y[finite].max() + margin)
    half = 0.5 * max(x1 - x0, y1 - y0)
    cx, cy = 0.5 * (x0 + x1), 0.5 * (y0 + y1)
    ax.set_xlim(cx - half, cx + half)
    ax.set_ylim(cy - half, cy + half)
    ax.set_aspect("equal", adjustable="box")
    ax.set_autoscale_on(False)


def animate(
    result: SimulationResult,
    path_to_gif: str | os.PathLike[str],
    fps: int = 15,
    max_frames: int = 150,
    *,
    dpi: int = 80,
    path_samples: int = 400,
    body_scale: float | None = None,
    arrow_scale: float | None = None,
    effective: bool = False,
) -> Path:
    """Write a GIF of the vehicle following the path, with its thrust arrows and its trail.

    Parameters
    ----------
    result
        The run to animate.
    path_to_gif
        Output file (``.gif``), written atomically (temporary file in the same directory,
        then ``os.replace``): an interrupted run leaves no partial file.
    fps
        Frames per second of the GIF.
    max_frames
        Largest number of frames; the run is subsampled evenly to fit (the GIF lasts
        ``frames / fps`` seconds, not the run's duration).
    dpi
        Resolution of the frames.
    path_samples
        Number of points the path is sampled at.
    body_scale, arrow_scale, effective
        As for :func:`varact.viz.plot_trajectory` (the automatic arrow scale looks at every
        frame).

    Returns
    -------
    pathlib.Path
        The written file.

    Raises
    ------
    MissingDependencyError
        pillow is not installed (``pip install pillow``).
    ValidationError
        Bad arguments (not a ``.gif`` name, non-positive fps or frame count, no rows).
    """
    item = as_results(result, "result")[0]
    target = Path(path_to_gif)
    if target.suffix.lower() != ".gif":
        raise ValidationError("path_to_gif", "a file name ending in .gif", str(target))
    if not isinstance(fps, (int, np.integer)) or isinstance(fps, bool) or fps <= 0:
        raise ValidationError("fps", "a positive integer", fps)
    if not isinstance(max_frames, (int, np.integer)) or isinstance(max_frames, bool) \
            or max_frames <= 0:
        raise ValidationError("max_frames", "a positive integer", max_frames)
    if not pillow_available():
        raise MissingDependencyError(
            "animate() writes GIFs with matplotlib's PillowWriter, which needs the 'pillow' "
            "package: install it with `pip install pillow`.")
    from matplotlib.animation import PillowWriter

    t = column(item, "t")
    if t.size == 0:
        raise ValidationError("result.timeseries", "at least one row", "an empty time series")
    x, y, theta = column(item, "x"), column(item, "y"), column(item, "theta_m")
    vehicle = item.vehicle
    eff = efficiency_array(item)
    thrust = thrust_array(item, effective)
    indices = np.unique(np.linspace(0, t.size - 1, min(t.size, int(max_frames))).round()
                        .astype(int))
    paths = [item.path] if item.path is not None else []
    scale = body_scale if body_scale is not None else body_scale_for(
        vehicle, _extent([item], paths, path_samples))
    color = result_color(0)
    if arrow_scale is None:
        arrow_scale = auto_arrow_scale(pose_thrust_ratios(thrust[indices], vehicle))

    fig, ax = plt.subplots(figsize=(6.0, 6.0), dpi=dpi, layout="constrained")
    try:
        for path in paths:
            points = path.sample(path_samples)
            ax.plot(points.x, points.y, color=PATH_COLOR, linestyle="--", linewidth=1.0)
        ax.plot(x, y, color=color, alpha=0.15, linewidth=1.0)
        trail, = ax.plot([], [], color=color, linewidth=1.6)
        clock = ax.text(0.02, 0.97, "", transform=ax.transAxes, va="top", fontsize=9)
        ax.set_xlabel(LABELS["x"])
        ax.set_ylabel(LABELS["y"])
        ax.set_title(default_title([item]))
        ax.grid(True, linewidth=0.4, alpha=0.5)
        _fix_limits(ax, x, y, 1.6 * scale * hull_size(vehicle))
        fig.canvas.draw()  # lay out once, then freeze the layout (much faster frames)
        fig.set_layout_engine("none")
        drawn: list = []

        def update(k: int) -> list:
            for artist in drawn:
                artist.remove()
            drawn.clear()
            trail.set_data(x[: k + 1], y[: k + 1])
            clock.set_text(f"t = {t[k]:.1f} s")
            if np.isfinite(x[k]) and np.isfinite(y[k]) and np.isfinite(theta[k]):
                parts = draw_vehicle(ax, vehicle, (x[k], y[k], theta[k]), thrust[k], eff[k],
                                     color, scale, arrow_scale)
                drawn.extend([parts["hull"], *parts["thrusters"], *parts["crosses"]])
                if parts["arrows"] is not None:
                    drawn.append(parts["arrows"])
            return [trail, clock, *drawn]

        movie = FuncAnimation(fig, update, frames=[int(k) for k in indices], blit=False,
                              repeat=False)
        atomic_write(target, lambda temporary: movie.save(
            temporary, writer=PillowWriter(fps=int(fps)), dpi=dpi))
    finally:
        plt.close(fig)
    return target
