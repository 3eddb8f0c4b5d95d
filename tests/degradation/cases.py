"""Efficiency sequences (ramps 1 -> 0, steps) and a runner that checks every step."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from varact import allocation as al
from varact.plant import crab3
from varact.sim.degradation import CASES, DegradationCase

#: control step of the open-loop sequences [s]
DT = 0.01
#: every registered allocator that respects the limits
LIMITED = tuple(name for name in ("qp", "wls", "hqp", "redistributed", "pinv-clip")
                if al.get(name).respects_limits)
#: the optimising ones (they deliver whatever is attainable)
OPTIMAL = ("qp", "wls", "hqp")

DEAD_ZONE_CASE = DegradationCase(
    "crab3-dead-zone", crab3(f_max=1.3, dead_zone=0.11), (0, 0, 0, 1.0, 0, 0), (0, 1),
    (0.3, 0.45), (2,), (0.15,))
VEHICLES = {**CASES, "crab3-dead-zone": DEAD_ZONE_CASE}


def sequences(n: int, steps: int = 51) -> dict[str, list[np.ndarray]]:
    """d sequences: uniform and per-thruster ramps 1 -> 0, a loss step and a uniform step."""
    ramp = np.linspace(1.0, 0.0, steps)
    out = {"uniform ramp": [np.full(n, level) for level in ramp]}
    for i in range(n):
        out[f"T{i + 1} ramp"] = [np.where(np.arange(n) == i, level, 1.0) for level in ramp]
    loss = np.where(np.arange(n) == 0, 0.0, 1.0)
    out["T1 loss step"] = [np.ones(n)] * 5 + [loss] * 25
    out["uniform step to 0.3"] = [np.ones(n)] * 5 + [np.full(n, 0.3)] * 25
    return out


@dataclass
class Step:
    """One allocation of a sequence."""

    d: np.ndarray
    problem: al.AllocationProblem
    forces: np.ndarray
    previous: np.ndarray | None
    path_residual: np.ndarray
    orientation_residual: np.ndarray | None = field(default=None)


def run_sequence(case: DegradationCase, allocator: str, ds, orientation: bool = True):
    """Allocate every step of ``ds`` in order, rate limits around the previous command."""
    made = al.get(allocator)
    previous = None
    out = []
    for d in ds:
        problem = case.problem(d, orientation=orientation, previous=previous, dt=DT)
        result = made.allocate(problem)
        out.append(Step(d, problem, result.forces, previous, result.residual["path"],
                        result.residual.get("orientation")))
        previous = result.forces
    return out
