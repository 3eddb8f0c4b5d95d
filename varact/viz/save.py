"""Write the standard set of figures of one or several runs as PNG files."""

from __future__ import annotations

import os
import re
from collections.abc import Callable, Sequence
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.figure import Figure

from varact.errors import ValidationError
from varact.sim.output import atomic_write
from varact.sim.result import SimulationResult
from varact.viz._common import as_results, result_labels
from varact.viz.efficiency import plot_efficiencies
from varact.viz.forces import plot_forces
from varact.viz.timing import plot_allocation_times
from varact.viz.tracking import plot_tracking
from varact.viz.trajectory import plot_trajectory

__all__ = ["FORCE_MODES", "save_figure", "save_figures"]

#: what ``save_figures(forces=...)`` accepts
FORCE_MODES = ("each", "overlay", "both")


def save_figure(fig: Figure, path: str | os.PathLike[str], dpi: int = 120,
                close: bool = True) -> Path:
    """Save ``fig`` as PNG at ``path`` atomically (temporary file, then rename).

    If saving fails, no partial file is left and an existing file at ``path`` is kept.
    The figure is closed afterwards (also on failure) unless ``close`` is false.
    """
    try:
        return atomic_write(path, lambda temporary: fig.savefig(temporary, format="png",
                                                                dpi=dpi))
    finally:
        if close:
            plt.close(fig)


def _slug(text: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.-]+", "-", text).strip("-.") or "run"


def _slugs(results: Sequence[SimulationResult]) -> list[str]:
    slugs = [_slug(label) for label in result_labels(results)]
    return [f"{slug}-{i + 1}" if slugs.count(slug) > 1 else slug
            for i, slug in enumerate(slugs)]


def _same_efficiencies(results: Sequence[SimulationResult]) -> bool:
    first = results[0]
    try:
        reference = first.efficiencies()
        return all(r.n_thrusters == first.n_thrusters and r.efficiencies().shape
                   == reference.shape and np.allclose(r.efficiencies(), reference,
                                                      equal_nan=True) for r in results[1:])
    except KeyError:
        return False


def save_figures(
    results: SimulationResult | Sequence[SimulationResult],
    out_dir: str | os.PathLike[str],
    prefix: str = "",
    *,
    forces: str = "each",
    dpi: int = 120,
) -> list[Path]:
    """Write the standard figures as PNG files into ``out_dir`` (created if needed).

    Files (each prefixed with ``prefix``): ``trajectory.png``, ``tracking.png``, the force
    figures, ``efficiencies.png`` and ``allocation_times.png``. With one result the force
    figure is ``forces.png``; with several, ``forces`` chooses one figure per result
    (``"each"``: ``forces_<allocator>.png``), one overlay (``"overlay"``:
    ``forces_overlay.png``, results must have the same thrusters) or both. The efficiencies
    are drawn once, or once per result (``efficiencies_<allocator>.png``) when the runs'
    efficiencies differ (state-dependent schedules).

    Every file is written atomically (temporary file in ``out_dir``, then ``os.replace``) and
    every figure is closed, also when one fails.

    Returns
    -------
    list of pathlib.Path
        The written files, in the order above.
    """
    items = as_results(results)
    if forces not in FORCE_MODES:
        raise ValidationError("forces", f"one of {FORCE_MODES}", forces)
    if not isinstance(prefix, str) or "/" in prefix or os.sep in prefix:
        raise ValidationError("prefix", "a file-name prefix without a directory separator",
                              prefix)
    if len(items) > 1 and forces in ("overlay", "both"):
        counts = {result.vehicle.n_thrusters for result in items}
        if len(counts) > 1:
            raise ValidationError("forces", "'each' for results with different thrusters "
                                  "(an overlay needs the same thrusters)", forces)
    directory = Path(out_dir)
    directory.mkdir(parents=True, exist_ok=True)
    slugs = _slugs(items)
    jobs: list[tuple[str, Callable[[], Figure]]] = [
        ("trajectory", lambda: plot_trajectory(items)),
        ("tracking", lambda: plot_tracking(items)),
    ]
    if len(items) == 1:
        jobs.append(("forces", lambda: plot_forces(items[0])))
    else:
        if forces in ("each", "both"):
            jobs += [(f"forces_{slug}", lambda r=r: plot_forces(r))
                     for slug, r in zip(slugs, items, strict=True)]
        if forces in ("overlay", "both"):
            jobs.append(("forces_overlay", lambda: plot_forces(items)))
    if len(items) == 1 or _same_efficiencies(items):
        jobs.append(("efficiencies", lambda: plot_efficiencies(items[0])))
    else:
        jobs += [(f"efficiencies_{slug}", lambda r=r: plot_efficiencies(r))
                 for slug, r in zip(slugs, items, strict=True)]
    jobs.append(("allocation_times", lambda: plot_allocation_times(items)))
    written = []
    before = set(plt.get_fignums())
    try:
        for name, make in jobs:
            written.append(save_figure(make(), directory / f"{prefix}{name}.png", dpi=dpi))
    finally:
        for number in set(plt.get_fignums()) - before:
            plt.close(number)
    return written
