"""Closed-loop simulation, scenarios, metrics and reports.

Examples
--------
>>> from varact.plant import crab3
>>> from varact.guidance import Circle
>>> from varact.sim import simulate
>>> result = simulate(crab3(), Circle((0, 0), 10), allocator="qp", duration=5.0,
...                   initial_state=[0, -9, 0, 0.5, 0, 0])
>>> sorted(result.metrics)[:2]
['alloc_fallbacks', 'alloc_time_median_us']
"""

from varact.sim.loop import simulate
from varact.sim.metrics import METRIC_NAMES, ActuatorLimits, MetricOptions, compute_metrics
from varact.sim.report import metrics_table
from varact.sim.result import EVENT_KINDS, SimEvent, SimulationResult
from varact.sim.scenario import Scenario, load_scenario, parse_scenario

__all__ = [
    "EVENT_KINDS",
    "METRIC_NAMES",
    "ActuatorLimits",
    "MetricOptions",
    "Scenario",
    "SimEvent",
    "SimulationResult",
    "compute_metrics",
    "load_scenario",
    "metrics_table",
    "parse_scenario",
    "simulate",
]
