"""The trajectory figure: path, tracks, the vehicle drawn at intervals with its thrust."""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.patches import Polygon, Rectangle
from numpy.typing import ArrayLike, NDArray

from varact.errors import ValidationError
from varact.sim.result import SimulationResult
from varact.viz._common import (
    as_results,
    coincident_groups,
    column,
    default_title,
    efficiency_array,
    event_label,
    result_labels,
    thrust_array,
)
from varact.viz.style import (
    EVENT_STYLES,
    LABELS,
    LOST_COLOR,
    PATH_COLOR,
    result_color,
    result_style,
)

__all__ = [
    "auto_arrow_scale",
    "body_scale_for",
    "draw_vehicle",
    "hull_outline",
    "hull_size",
    "plot_trajectory",
    "pose_thrust_ratios",
    "travelled_fraction",
]

#: below this fraction of the plot extent, the vehicle is drawn magnified
_SMALLEST_FRACTION = 0.02
#: the size (fraction of the extent) a magnified vehicle is drawn at
_MAGNIFIED_FRACTION = 0.04
#: below this |thrust| / limit ratio (largest drawn), the arrows are magnified
_SMALL_THRUST = 0.25
#: longest magnified arrow, in hull half-lengths
_LONGEST_ARROW = 3.0
#: zoom on the tracks when they span less than this fraction of the whole extent
_ZOOM_BELOW = 1.0 / 3.0


def hull_size(vehicle: Any) -> float:
    """Half-length ``a`` [m] of the drawn hull: 1.25 times the farthest thruster coordinate.

    A vehicle whose thrusters all sit at the origin gets 1 m.
    """
    coords = [abs(c) for t in vehicle.thrusters for c in (t.x, t.y)]
    extent = max(coords, default=0.0)
    return 1.25 * extent if extent > 0 else 1.0


def hull_outline(vehicle: Any) -> NDArray[np.float64]:
    """Body-frame outline (k, 2) [m] of a generic hull enclosing the thrusters, bow along +x."""
    a = hull_size(vehicle)
    widest = max((abs(t.y) for t in vehicle.thrusters), default=0.0)
    b = max(1.25 * widest, 0.45 * a)
    return np.array([[a, 0.0], [0.4 * a, b], [-a, b], [-a, -b], [0.4 * a, -b]])


def body_scale_for(vehicle: Any, extent: float) -> float:
    """Magnification of the drawn vehicle so it stays visible on a plot ``extent`` [m] wide.

    1 (true size) unless the hull is smaller than 2 % of the extent, in which case it is
    magnified to about 4 % of it (the factor rounded down to 1, 2 or 5 times a power of ten).
    """
    a = hull_size(vehicle)
    if extent > 0 and a < _SMALLEST_FRACTION * extent:
        return _round_down(_MAGNIFIED_FRACTION * extent / a)
    return 1.0


def _round_down(value: float) -> float:
    """The largest of 1, 2 or 5 times a power of ten that is <= ``value`` (``value > 0``)."""
    decade = 10.0 ** math.floor(math.log10(value))
    return max(step * decade for step in (1.0, 2.0, 5.0) if step * decade <= value)


def _rotate(points: NDArray[np.float64], angle: float) -> NDArray[np.float64]:
    c, s = math.cos(angle), math.sin(angle)
    return points @ np.array([[c, s], [-s, c]])


def draw_vehicle(
    ax: Axes,
    vehicle: Any,
    pose: Sequence[float],
    thrust: Sequence[float] | None = None,
    efficiency: Sequence[float] | None = None,
    color: str = "k",
    scale: float = 1.0,
    arrow_scale: float = 1.0,
) -> dict[str, Any]:
    """Draw the vehicle at ``pose = (x, y, theta_m)`` with its thrusters and thrust arrows.

    Parameters
    ----------
    ax
        Where to draw.
    vehicle
        A :class:`~varact.plant.Vehicle`.
    pose
        Position [m] and heading [rad].
    thrust
        Thrust of each thruster [N]; each arrow starts at the thruster, points along its
        force on the vehicle and is ``|f_i| / max(|f_min|, f_max) * a * scale * arrow_scale``
        long (with ``arrow_scale = 1`` a full-thrust arrow is one hull half-length ``a``).
        ``None``: no arrows.
    efficiency
        Efficiency of each thruster; 0 draws it greyed and crossed (lost). Default: all 1.
    color
        Colour of the hull, the thrusters and the arrows.
    scale
        Magnification of the drawing (1 = true size).
    arrow_scale
        Extra magnification of the thrust arrows.

    Returns
    -------
    dict
        The artists: ``"hull"``, ``"thrusters"`` (one patch each), ``"arrows"`` (a quiver or
        ``None``), ``"crosses"`` (markers of the lost thrusters).
    """
    x0, y0, heading = (float(value) for value in pose)
    origin = np.array([x0, y0])
    n = vehicle.n_thrusters
    d = np.ones(n) if efficiency is None else np.asarray(efficiency, dtype=float)
    lost = d <= 0.0
    a = hull_size(vehicle)
    hull = Polygon(origin + scale * _rotate(hull_outline(vehicle), heading), closed=True,
                   facecolor=color, alpha=0.15, edgecolor=color, linewidth=1.0, zorder=3,
                   gid="hull")
    ax.add_patch(hull)
    box = np.array([[0.125, 0.06], [-0.125, 0.06], [-0.125, -0.06], [0.125, -0.06]]) * a
    patches, crosses = [], []
    positions = np.empty((n, 2))
    directions = np.empty((n, 2))
    for i, thruster in enumerate(vehicle.thrusters):
        centre = origin + scale * _rotate(np.array([[thruster.x, thruster.y]]), heading)[0]
        positions[i] = centre
        angle = heading + thruster.angle
        directions[i] = (math.cos(angle), math.sin(angle))
        corners = centre + scale * _rotate(box, angle)
        patch = Polygon(corners, closed=True, zorder=4, linewidth=0.8,
                        facecolor=LOST_COLOR if lost[i] else color,
                        edgecolor=LOST_COLOR if lost[i] else "k",
                        gid="thruster-lost" if lost[i] else "thruster")
        ax.add_patch(patch)
        patches.append(patch)
        if lost[i]:
            crosses.extend(ax.plot(*centre, marker="x", color="k", markersize=7,
                                   markeredgewidth=1.5, zorder=5, gid="lost-cross"))
    arrows = None
    if thrust is not None:
        force = np.asarray(thrust, dtype=float)
        limits = np.array([max(abs(t.f_min), abs(t.f_max)) for t in vehicle.thrusters])
        lengths = np.where(np.isfinite(force), force, 0.0) / limits * a * scale * arrow_scale
        vectors = directions * lengths[:, None]
        colors = [LOST_COLOR if lost[i] else color for i in range(n)]
        arrows = ax.quiver(positions[:, 0], positions[:, 1], vectors[:, 0], vectors[:, 1],
                           angles="xy", scale_units="xy", scale=1.0, color=colors,
                           width=0.004, minlength=0.0, zorder=6, gid="thrust")
    return {"hull": hull, "thrusters": patches, "arrows": arrows, "crosses": crosses}


def _pose_indices(times: NDArray[np.float64], poses: int | Sequence[float]) -> list[int]:
    if isinstance(poses, (int, np.integer)) and not isinstance(poses, bool):
        if poses < 0:
            raise ValidationError("poses", "a number of poses >= 0 or a list of times [s]",
                                  poses)
        if poses == 0 or times.size == 0:
            return []
        return sorted({int(i) for i in np.linspace(0, times.size - 1, int(poses)).round()})
    wanted = np.asarray(poses, dtype=float).ravel()
    return [int(np.argmin(np.abs(times - value))) for value in wanted]


def pose_thrust_ratios(thrust: NDArray[np.float64], vehicle: Any) -> NDArray[np.float64]:
    """Largest ``|thrust_i| / max(|f_min|, f_max)`` over the thrusters, per row of ``thrust``.

    Non-finite thrusts count as 0.
    """
    limits = np.array([max(abs(t.f_min), abs(t.f_max)) for t in vehicle.thrusters])
    rows = np.atleast_2d(np.asarray(thrust, dtype=float))
    if rows.size == 0:
        return np.zeros(rows.shape[0])
    values = np.where(np.isfinite(rows), np.abs(rows), 0.0) / limits
    return values.max(axis=1)


def auto_arrow_scale(ratios: ArrayLike) -> float:
    """Arrow magnification from the per-pose largest ``|thrust| / limit`` ratios.

    1 (a full-thrust arrow is one hull half-length) unless the typical (median) pose uses
    less than a quarter of the limits: the arrows are then magnified so that the typical
    largest arrow is about half a hull half-length, but no arrow longer than three hull
    half-lengths (a transient at full thrust), rounded down to 1, 2 or 5 times a power of
    ten and never below 1.
    """
    values = np.asarray(ratios, dtype=float).ravel()
    values = values[np.isfinite(values) & (values > 0)]
    if values.size == 0:
        return 1.0
    typical, largest = float(np.median(values)), float(values.max())
    if typical >= _SMALL_THRUST:
        return 1.0
    wanted = min(0.5 / typical, _LONGEST_ARROW / largest)
    return 1.0 if wanted <= 1.0 else _round_down(wanted)


def _extent(results: Sequence[SimulationResult], paths: list[Any], samples: int) -> float:
    xs, ys = [], []
    for path in paths:
        points = path.sample(samples)
        xs.append(np.asarray(points.x, dtype=float))
        ys.append(np.asarray(points.y, dtype=float))
    for result in results:
        xs.append(column(result, "x"))
        ys.append(column(result, "y"))
    x = np.concatenate(xs)
    y = np.concatenate(ys)
    finite = np.isfinite(x) & np.isfinite(y)
    if not finite.any():
        return 0.0
    return float(max(np.ptp(x[finite]), np.ptp(y[finite])))


def _bounds(results: Sequence[SimulationResult]) -> tuple[float, float, float, float] | None:
    """``(x0, x1, y0, y1)`` of the finite positions of all tracks [m], ``None`` if none."""
    xs = np.concatenate([column(result, "x") for result in results])
    ys = np.concatenate([column(result, "y") for result in results])
    finite = np.isfinite(xs) & np.isfinite(ys)
    if not finite.any():
        return None
    return (float(xs[finite].min()), float(xs[finite].max()), float(ys[finite].min()),
            float(ys[finite].max()))


def travelled_fraction(results: Sequence[SimulationResult], paths: list[Any],
                       samples: int = 400) -> float:
    """Size of the tracks' bounding box over that of tracks and paths together (0 to 1).

    1 when the vehicle travelled the whole path (or there is no path); small when a long
    path dwarfs the part the run covered.
    """
    bounds = _bounds(results)
    whole = _extent(results, paths, samples)
    if bounds is None or whole <= 0:
        return 1.0
    size = max(bounds[1] - bounds[0], bounds[3] - bounds[2])
    return float(min(1.0, size / whole))


def plot_trajectory(
    results: SimulationResult | Sequence[SimulationResult],
    ax: Axes | None = None,
    *,
    poses: int | Sequence[float] = 6,
    path_samples: int = 400,
    effective: bool = False,
    body_scale: float | None = None,
    arrow_scale: float | None = None,
    event_kinds: Sequence[str] = ("fault",),
    title: str | None = None,
    zoom: bool | None = None,
    inset: bool = True,
) -> Figure:
    """Plot the path, the vehicle's track(s), the vehicle at intervals, and the fault instants.

    Overlaid tracks differ in colour, line style and sparse markers; when tracks coincide
    a note says which. A long path of which the run covers a small part (the tracks span
    less than a third of the path's extent) is zoomed on the travelled part, with the whole
    path and the zoomed area in an inset.

    Parameters
    ----------
    results
        One :class:`~varact.sim.result.SimulationResult` or several (e.g. one per allocator),
        overlaid in distinct colours with a legend naming ``result.allocator``.
    ax
        Axes to draw on (default: a new figure).
    poses
        How many evenly spaced poses to draw the vehicle at (0: none), or the times [s].
    path_samples
        Number of points the path is sampled at.
    effective
        Draw the arrows for the effective force ``d_i * thrust_i`` instead of the produced
        thrust ``thrust_i``.
    body_scale
        Magnification of the drawn vehicle; default: true size, unless the vehicle would be
        smaller than 2 % of the plot (it is then magnified, and the factor written on the plot).
    arrow_scale
        Magnification of the thrust arrows (a full-thrust arrow is ``arrow_scale`` hull
        half-lengths); default: :func:`auto_arrow_scale` of the drawn poses (1 unless the
        thrusts are small compared with the limits; a factor other than 1 is written on the
        plot). The same factor is used for every overlaid result, so their arrows compare.
    event_kinds
        Kinds of events marked on the tracks (at the position at the event's time).
    title
        Axes title (default: the label, with the allocator for a single result).
    zoom
        Zoom on the travelled part: ``True``, ``False``, or ``None`` (default) to zoom when
        the tracks span less than a third of the whole extent.
    inset
        With a zoom, draw the whole path, the tracks and the zoomed area in an inset.

    Returns
    -------
    matplotlib.figure.Figure
    """
    items = as_results(results)
    if ax is None:
        fig, ax = plt.subplots(figsize=(7.0, 7.0), layout="constrained")
    else:
        fig = ax.figure
    labels = result_labels(items)
    paths: list[Any] = []
    for result in items:
        if result.path is not None and all(result.path is not p for p in paths):
            paths.append(result.path)
    fraction = travelled_fraction(items, paths, path_samples)
    zoomed = fraction < _ZOOM_BELOW if zoom is None else bool(zoom)
    zoomed = zoomed and _bounds(items) is not None
    # a zoomed path is sampled densely enough to stay smooth in the travelled part
    samples = path_samples if not zoomed else int(min(20 * path_samples, path_samples
                                                       / max(fraction, 1e-3)))
    for index, path in enumerate(paths):
        points = path.sample(samples)
        ax.plot(points.x, points.y, color=PATH_COLOR, linestyle="--", linewidth=1.2,
                label="path" if index == 0 else None, zorder=2, gid="path")
    extent = _extent(items, paths, path_samples)
    if zoomed:
        x0, x1, y0, y1 = _bounds(items)  # type: ignore[misc]
        extent = max(x1 - x0, y1 - y0)
    scales = set()
    annotated: set[tuple[float, str]] = set()
    drawn = []
    for result in items:
        indices = _pose_indices(column(result, "t"), poses)
        drawn.append((indices, thrust_array(result, effective), efficiency_array(result)))
    if arrow_scale is None:
        ratios = [pose_thrust_ratios(thrust[indices], result.vehicle)
                  for result, (indices, thrust, _) in zip(items, drawn, strict=True) if indices]
        arrow_scale = auto_arrow_scale(np.concatenate(ratios) if ratios else [])
    bounds = _bounds(items)
    centre_x = 0.5 * (bounds[0] + bounds[1]) if bounds else 0.0
    tracks = [np.concatenate([column(r, "x"), column(r, "y")]) for r in items]
    groups = coincident_groups(tracks, labels) if len(items) > 1 else []
    # a result whose track coincides with an earlier one gets no vehicle drawings of its own
    repeated = {label for group in groups for label in group[1:]}
    for index, result in enumerate(items):
        color = result_color(index)
        t = column(result, "t")
        x, y, theta = column(result, "x"), column(result, "y"), column(result, "theta_m")
        ax.plot(x, y, linewidth=1.6, label=labels[index], zorder=2.5, gid="track",
                **result_style(index, x.size, len(items)))
        if x.size:
            ax.plot(x[0], y[0], marker="o", color=color, markersize=5, zorder=3, gid="start")
        vehicle = result.vehicle
        scale = body_scale if body_scale is not None else body_scale_for(vehicle, extent)
        scales.add(round(scale, 3))
        indices, thrust, eff = drawn[index]
        for k in ([] if labels[index] in repeated else indices):
            if not (np.isfinite(x[k]) and np.isfinite(y[k]) and np.isfinite(theta[k])):
                continue
            draw_vehicle(ax, vehicle, (x[k], y[k], theta[k]), thrust[k], eff[k], color, scale,
                         arrow_scale)
        for event in result.events:
            if event.kind not in event_kinds or t.size == 0:
                continue
            if not (t[0] <= event.time <= t[-1]):
                continue
            px, py = np.interp(event.time, t, x), np.interp(event.time, t, y)
            style = EVENT_STYLES.get(event.kind)
            marker_color = style.color if style else "k"
            ax.plot(px, py, marker="X", color=marker_color, markeredgecolor="k",
                    markersize=9, zorder=7, linestyle="none", gid=f"{event.kind}-marker")
            key = (round(event.time, 6), event.description)
            if key not in annotated:
                annotated.add(key)
                # written towards the middle of the plot, so it is never cut at an edge
                right = px > centre_x
                ax.annotate(f"{event_label(event, vehicle, result)} t={event.time:g} s",
                            (px, py), xytext=(-8 if right else 8, 6),
                            textcoords="offset points", fontsize=8, color=marker_color,
                            ha="right" if right else "left", zorder=8, gid="event-text",
                            bbox={"boxstyle": "round,pad=0.15", "facecolor": "white",
                                  "alpha": 0.7, "linewidth": 0})
    notes = []
    if groups:
        notes.append("; ".join(", ".join(g[:-1]) + f" and {g[-1]} coincide"
                               for g in groups) + " (vehicle drawn once)")
    magnified = sorted(s for s in scales if s != 1.0)
    if magnified:
        notes.append("vehicle drawn " + ", ".join(f"x{s:g}" for s in magnified))
    if arrow_scale != 1.0 and any(indices for indices, _, _ in drawn):
        notes.append(f"thrust arrows x{arrow_scale:g}")
    if zoomed and bounds is not None:
        margin = 0.08 * max(extent, 1e-9) + 1.3 * max(scales, default=1.0) * max(
            hull_size(r.vehicle) for r in items)
        ax.set_xlim(bounds[0] - margin, bounds[1] + margin)
        ax.set_ylim(bounds[2] - margin, bounds[3] + margin)
        notes.append(f"zoomed on the travelled part ({100 * fraction:.0f} % of the extent)")
        if inset:
            _draw_inset(ax, items, paths, path_samples, bounds, margin)
    if notes:
        ax.text(0.01, 0.01, "\n".join(notes), transform=ax.transAxes, fontsize=8,
                color="0.3", ha="left", va="bottom", gid="scale-note")
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel(LABELS["x"])
    ax.set_ylabel(LABELS["y"])
    ax.grid(True, linewidth=0.4, alpha=0.5)
    if title is None:
        title = default_title(items)
    if title:
        ax.set_title(title)
    # outside the axes: the legend never hides the tracks
    ax.legend(loc="upper left", bbox_to_anchor=(1.02, 1.0), fontsize=8, borderaxespad=0.0)
    return fig


#: side of the whole-path inset, as a fraction of the main axes
_INSET_SIZE = 0.3


def _emptiest_corner(ax: Axes, items: Sequence[SimulationResult],
                     size: float) -> tuple[float, float, float, float]:
    """Bounds (axes fraction) of the corner square of ``size`` holding the fewest track points."""
    (x0, x1), (y0, y1) = ax.get_xlim(), ax.get_ylim()
    fx = np.concatenate([(column(r, "x") - x0) / (x1 - x0) for r in items])
    fy = np.concatenate([(column(r, "y") - y0) / (y1 - y0) for r in items])
    corners = [(1 - size - 0.01, 1 - size - 0.01), (0.01, 1 - size - 0.01),
               (1 - size - 0.01, 0.06), (0.01, 0.06)]

    def inside(corner: tuple[float, float]) -> int:
        cx, cy = corner
        return int(np.count_nonzero((fx >= cx) & (fx <= cx + size) & (fy >= cy)
                                    & (fy <= cy + size)))

    cx, cy = min(corners, key=inside)
    return (cx, cy, size, size)


def _draw_inset(ax: Axes, items: Sequence[SimulationResult], paths: list[Any], samples: int,
                bounds: tuple[float, float, float, float], margin: float) -> Axes:
    """The whole path, the tracks and the zoomed rectangle, in the emptiest corner of ``ax``."""
    inset = ax.inset_axes(_emptiest_corner(ax, items, _INSET_SIZE))
    inset.set_gid("whole-path-inset")
    for path in paths:
        points = path.sample(samples)
        inset.plot(points.x, points.y, color=PATH_COLOR, linestyle="--", linewidth=0.8)
    for index, result in enumerate(items):
        inset.plot(column(result, "x"), column(result, "y"), color=result_color(index),
                   linewidth=1.0)
    x0, x1, y0, y1 = bounds
    inset.add_patch(Rectangle((x0 - margin, y0 - margin), x1 - x0 + 2 * margin,
                              y1 - y0 + 2 * margin, fill=False, edgecolor="k",
                              linewidth=0.8, gid="zoom-area"))
    inset.set_aspect("equal", adjustable="datalim")
    inset.set_title("whole path", fontsize=7)
    inset.tick_params(labelsize=6)
    return inset
