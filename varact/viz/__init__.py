"""Figures of varact runs (matplotlib, works with the non-interactive Agg backend).

Every function takes one :class:`~varact.sim.result.SimulationResult` or several (one per
allocator, overlaid in distinct colours) and returns the :class:`matplotlib.figure.Figure`;
most accept the axes to draw on. Axes carry units and events (faults, law switches) are
drawn and labelled where they happened.

- :func:`plot_trajectory`: path, tracks, the vehicle at intervals with its thrust arrows,
  lost thrusters greyed and crossed, fault instants marked.
- :func:`plot_tracking`: y1, psi - delta and nu against time.
- :func:`plot_forces`: commanded and produced force per thruster, limits and dead zones.
- :func:`plot_efficiencies`: d_i(t), and the controller's estimate where it differs.
- :func:`plot_comparison`: allocators side by side after a fault, one shared time axis:
  |y1|, heading, yaw rate and the forces against their limits as small multiples.
- :func:`plot_allocation_times`: allocation time histogram per allocator, median and p99.
- :func:`plot_degradation`: attained over demanded path acceleration against a uniform ``d``,
  one line per allocator, beside the best the bounds allow.
- :func:`plot_sweep_lines`, :func:`plot_sweep_map`: a sweep store's metric against one or two
  swept parameters, per allocator (:func:`save_sweep_figures` writes them next to the store).
- :func:`animate`: a GIF of the run (needs pillow).
- :func:`save_figures`: the standard set as PNG files, written atomically.
"""

from varact.viz.animation import MissingDependencyError, animate, pillow_available
from varact.viz.comparison import plot_comparison
from varact.viz.degradation import plot_degradation
from varact.viz.efficiency import plot_efficiencies
from varact.viz.forces import plot_forces
from varact.viz.save import save_figure, save_figures
from varact.viz.sweep import plot_sweep_lines, plot_sweep_map, save_sweep_figures
from varact.viz.timing import plot_allocation_times
from varact.viz.tracking import plot_tracking
from varact.viz.trajectory import draw_vehicle, plot_trajectory

__all__ = [
    "MissingDependencyError",
    "animate",
    "draw_vehicle",
    "pillow_available",
    "plot_allocation_times",
    "plot_comparison",
    "plot_degradation",
    "plot_efficiencies",
    "plot_forces",
    "plot_sweep_lines",
    "plot_sweep_map",
    "plot_tracking",
    "plot_trajectory",
    "save_figure",
    "save_figures",
    "save_sweep_figures",
]
