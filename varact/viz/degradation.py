"""The degradation-curve figure: attained over demanded path acceleration against d."""

from __future__ import annotations

from collections.abc import Mapping

import matplotlib.pyplot as plt
import pandas as pd
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from varact.viz.style import result_color

__all__ = ["plot_degradation"]


def plot_degradation(
    curves: pd.DataFrame | Mapping[str, pd.DataFrame],
    axes: Axes | list[Axes] | None = None,
    *,
    title: str | None = None,
) -> Figure:
    """Plot the attained fraction of the path task against ``d``, one line per allocator.

    The best attainable fraction within the force bounds (bounded least squares, no
    allocator involved) is the dashed black line: an allocator on it delivers everything the
    thrusters can.

    Parameters
    ----------
    curves
        A frame of :func:`varact.sim.degradation.degradation_curve`, or a mapping
        ``case name -> frame`` (one panel per case, side by side).
    axes
        Axes to draw on, one per panel (default: a new figure).
    title
        Figure title (each panel is titled with its case).

    Returns
    -------
    matplotlib.figure.Figure
    """
    panels = {"": curves} if isinstance(curves, pd.DataFrame) else dict(curves)
    if axes is None:
        columns = len(panels) if len(panels) <= 2 else 2
        rows = -(-len(panels) // columns)
        fig, made = plt.subplots(rows, columns, figsize=(4.2 * columns + 0.6, 3.3 * rows),
                                 layout="constrained", sharey=True, squeeze=False)
        axes_list = list(made.ravel())
        for spare in axes_list[len(panels):]:
            spare.set_visible(False)
    else:
        axes_list = [axes] if isinstance(axes, Axes) else list(axes)
        fig = axes_list[0].figure
    for ax, (name, frame) in zip(axes_list, panels.items(), strict=False):
        reference = frame.groupby("d", sort=True)["attainable"].first()
        ax.plot(reference.index, reference.to_numpy(), "k--", lw=2.2, alpha=0.45,
                label="attainable (bounds)")
        for k, (allocator, rows) in enumerate(frame.groupby("allocator", sort=False)):
            rows = rows.sort_values("d")
            ax.plot(rows["d"], rows["attained"], color=result_color(k), lw=1.3,
                    marker="o", ms=2.5, label=allocator)
        ax.set_xlabel("efficiency d [-]")
        ax.set_ylabel("attained / demanded [-]")
        ax.set_xlim(0.0, 1.0)
        ax.set_ylim(-0.02, 1.05)
        ax.grid(alpha=0.3)
        if name:
            ax.set_title(name)
    axes_list[0].legend(fontsize=7, loc="lower right")
    fig.suptitle(title or "path acceleration attained over demanded, against efficiency d")
    return fig
