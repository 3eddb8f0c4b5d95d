"""What a closed-loop run returns: time series, events, metrics, and what was simulated."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pandas as pd
from numpy.typing import NDArray

from varact.sim.columns import command_column, efficiency_column, thrust_column

__all__ = ["EVENT_KINDS", "SimEvent", "SimulationResult"]

#: kinds of :class:`SimEvent`
EVENT_KINDS = (
    "fault",          # an efficiency schedule changed (step, ramp start/end, custom)
    "law-initial",    # the law chosen at the start
    "law-switch",     # the law selector switched between C and C'
    "cannot-follow",  # the actuation left cannot follow the path (rank <= 1)
    "fallback",       # the allocator fell back after a solver failure
    "path-end",       # the virtual target reached the end of an open path
    "diverged",       # non-finite state or |y1| beyond the divergence bound
)


@dataclass(frozen=True)
class SimEvent:
    """Something that happened during a run.

    Attributes
    ----------
    time
        When [s].
    kind
        One of :data:`EVENT_KINDS`.
    description
        Human-readable text.
    data
        Extra details (thruster index, from/to law, status ...).
    """

    time: float
    kind: str
    description: str
    data: dict[str, Any] = field(default_factory=dict)

    def as_dict(self) -> dict[str, Any]:
        """Return a JSON-ready dict."""
        return {"time": self.time, "kind": self.kind, "description": self.description,
                **{k: v for k, v in self.data.items() if isinstance(v, (int, float, str, bool))}}


@dataclass
class SimulationResult:
    """The outcome of :func:`varact.sim.simulate`.

    Attributes
    ----------
    timeseries
        One row per control step (columns: :mod:`varact.sim.columns`).
    events
        Faults, law switches, fallbacks, end of path, divergence, in time order.
    metrics
        :func:`varact.sim.metrics.compute_metrics` of the run.
    vehicle
        The simulated :class:`~varact.plant.Vehicle`.
    path
        The followed path (a :class:`varact.guidance.paths.Path`).
    allocator
        Name of the allocator.
    dt
        Control period [s].
    task_priorities
        Task name -> priority level, for the tasks that appeared in the run.
    label
        Free label (scenario name).
    """

    timeseries: pd.DataFrame
    events: list[SimEvent]
    metrics: dict[str, Any]
    vehicle: Any
    path: Any
    allocator: str
    dt: float
    task_priorities: dict[str, int] = field(default_factory=dict)
    label: str = ""

    @property
    def n_thrusters(self) -> int:
        """Number of thrusters."""
        return int(self.vehicle.n_thrusters)

    @property
    def time(self) -> NDArray[np.float64]:
        """Control-step times [s]."""
        return self.timeseries["t"].to_numpy()

    def commands(self) -> NDArray[np.float64]:
        """Commanded forces, shape (steps, n) [N]."""
        return self.timeseries[[command_column(i) for i in range(self.n_thrusters)]].to_numpy()

    def thrusts(self) -> NDArray[np.float64]:
        """Produced thrust, shape (steps, n) [N]."""
        return self.timeseries[[thrust_column(i) for i in range(self.n_thrusters)]].to_numpy()

    def efficiencies(self) -> NDArray[np.float64]:
        """True efficiencies, shape (steps, n)."""
        return self.timeseries[[efficiency_column(i)
                                for i in range(self.n_thrusters)]].to_numpy()

    def events_of(self, kind: str) -> list[SimEvent]:
        """The events of one kind."""
        return [event for event in self.events if event.kind == kind]

    @property
    def fault_times(self) -> list[float]:
        """Times of the fault events [s]."""
        return [event.time for event in self.events_of("fault")]

    def efficiency_change(self, event: SimEvent) -> int:
        """+1 if a fault event's thruster recovers after it, -1 if it weakens, 0 if unknown.

        0 when it cannot be told (no thruster, no efficiency column, no change). Read from the
        recorded efficiency: the last sample before the event against the last sample before
        the thruster's next event (or the end of the run).
        """
        thruster = (event.data or {}).get("thruster")
        if not isinstance(thruster, (int, np.integer)) or isinstance(thruster, bool):
            return 0
        column = efficiency_column(int(thruster))
        if column not in self.timeseries.columns:
            return 0
        t = self.timeseries["t"].to_numpy(dtype=float)
        d = self.timeseries[column].to_numpy(dtype=float)
        if t.size == 0:
            return 0
        later = [e.time for e in self.events if e.kind == "fault" and e.time > event.time
                 and (e.data or {}).get("thruster") == thruster]
        end = min(later) if later else math.inf
        before = d[max(0, int(np.searchsorted(t, event.time, side="left")) - 1)]
        after_index = int(np.searchsorted(t, end, side="left")) - 1
        after = d[min(max(after_index, 0), t.size - 1)]
        if not (np.isfinite(before) and np.isfinite(after)) or abs(after - before) < 1e-9:
            return 0
        return 1 if after > before else -1

    def event_kind_label(self, event: SimEvent) -> str:
        """The event's kind in words: ``"recovery"`` for a fault that is a recovery."""
        if event.kind == "fault" and self.efficiency_change(event) > 0:
            return "recovery"
        return event.kind
