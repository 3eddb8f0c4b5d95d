"""The degradation curve: how much of the path task an allocator delivers as the thrusters weaken.

One allocation problem per efficiency level ``d``: a vehicle at a cruise state is asked for a
path acceleration (and, where the vehicle has one, an orientation acceleration at priority 2),
with the actuation ``A = A' diag(d)``. For each allocator the curve records the *attained
fraction* of the path task,

    attained = 1 - |G_p f - t_p| / |t_p|        (1 when the path task is delivered)

next to the *attainable* fraction, the same measure for the best forces within the bounds,
``1 - min_{lower <= f <= upper} |G_p f - t_p| / |t_p|``, from a bounded least-squares solve
(:func:`scipy.optimize.lsq_linear`), which does not involve any allocator. Tasks are
accelerations: ``G = (M^-1 A)[rows]`` and ``t = a* + (M^-1 b(state))[rows]`` with ``b`` the
dynamics' bias (drag, Coriolis) [m/s^2, rad/s^2].
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import pandas as pd
from numpy.typing import ArrayLike, NDArray
from scipy.optimize import lsq_linear

from varact import allocation as al
from varact.errors import ValidationError
from varact.plant import Vehicle, crab3, seed_auv, supply_vessel, twin_propeller

__all__ = [
    "CASES",
    "DegradationCase",
    "best_fraction",
    "degradation_curve",
    "efficiency_pattern",
    "get_case",
]

Array = NDArray[np.float64]


@dataclass(frozen=True)
class DegradationCase:
    """A vehicle, a cruise state and the accelerations its path (and orientation) task demand.

    Attributes
    ----------
    name
        Label.
    vehicle
        The vehicle (limits, geometry, dynamics).
    state
        ``[x, y, theta_m, u, v, r]`` at which the bias is evaluated [m, rad, m/s, rad/s].
    path_rows
        Rows of ``nu_dot = (u_dot, v_dot, r_dot)`` the path task controls (law C: surge and
        sway; law C' for a vehicle with no lateral force: surge and yaw).
    path_acceleration
        Demanded path accelerations [m/s^2 or rad/s^2].
    orientation_rows, orientation_acceleration
        The priority-2 orientation task (empty: none).
    """

    name: str
    vehicle: Vehicle
    state: tuple[float, ...]
    path_rows: tuple[int, ...]
    path_acceleration: tuple[float, ...]
    orientation_rows: tuple[int, ...] = ()
    orientation_acceleration: tuple[float, ...] = ()

    def problem(
        self,
        efficiency: ArrayLike,
        *,
        orientation: bool = True,
        previous: ArrayLike | None = None,
        dt: float | None = None,
    ) -> al.AllocationProblem:
        """The allocation problem at efficiencies ``d`` (n,).

        With ``previous`` and ``dt`` [s], the vehicle's rate limits apply around ``previous``
        [N]; the effort is the closed loop's default (``effort="efficiency"``).
        """
        d = np.asarray(efficiency, dtype=float)
        vehicle = self.vehicle
        M_inv = vehicle.dynamics.M_inv
        B = M_inv @ (vehicle.geometry * d)
        offset = M_inv @ vehicle.dynamics.bias(np.asarray(self.state, dtype=float))
        rows = list(self.path_rows)
        tasks = [al.Task("path", B[rows], np.asarray(self.path_acceleration) + offset[rows], 1)]
        if orientation and self.orientation_rows:
            rows_o = list(self.orientation_rows)
            tasks.append(al.Task("orientation", B[rows_o],
                                 np.asarray(self.orientation_acceleration) + offset[rows_o], 2))
        weight, linear = al.efficiency_effort(d)
        rates = vehicle.rate_limits if previous is not None else None
        return al.AllocationProblem(
            tasks, vehicle.lower, vehicle.upper, dead_zones=vehicle.dead_zones,
            previous=previous, rate_limits=rates, dt=dt if previous is not None else None,
            effort_weight=weight, effort_linear=linear, efficiency=d)


#: the four vehicles of the degradation suite and curve (demands well inside nominal capability)
CASES: dict[str, DegradationCase] = {
    "crab3": DegradationCase("crab3", crab3(), (0, 0, 0, 1.0, 0, 0), (0, 1), (0.6, 0.9),
                             (2,), (0.3,)),
    "twin-propeller": DegradationCase("twin-propeller", twin_propeller(), (0, 0, 0, 1.0, 0, 0),
                                      (0, 2), (0.6, 0.2)),
    "seed-auv": DegradationCase("seed-auv", seed_auv(), (0, 0, 0, 1.0, 0, 0), (0, 1),
                                (0.1, 0.05), (2,), (0.02,)),
    "supply-vessel": DegradationCase("supply-vessel", supply_vessel(), (0, 0, 0, 2.0, 0, 0),
                                     (0, 1), (0.05, 0.03), (2,), (0.0,)),
}


def get_case(name: str) -> DegradationCase:
    """Return the case ``name`` of :data:`CASES`."""
    if name not in CASES:
        raise ValidationError("case", f"one of {sorted(CASES)}", name)
    return CASES[name]


def efficiency_pattern(n: int, level: float, pattern: str | int = "uniform") -> Array:
    """Return the efficiencies of one level ``d`` (n,).

    Every thruster at ``level`` (``pattern="uniform"``), or only thruster ``pattern`` (an
    index), the others at 1.
    """
    if pattern == "uniform":
        return np.full(n, float(level))
    if isinstance(pattern, (int, np.integer)) and not isinstance(pattern, bool) \
            and 0 <= pattern < n:
        d = np.ones(n)
        d[int(pattern)] = level
        return d
    raise ValidationError("pattern", f"'uniform' or a thruster index 0..{n - 1}", pattern)


def best_fraction(G: ArrayLike, target: ArrayLike, lower: ArrayLike,
                  upper: ArrayLike) -> float:
    """Return ``1 - min |G f - target| / |target|`` over ``lower <= f <= upper`` (2-norms).

    A bounded least-squares solve (scipy, BVLS); 1 when the task is attainable.
    """
    G = np.atleast_2d(np.asarray(G, dtype=float))
    t = np.asarray(target, dtype=float)
    size = float(np.linalg.norm(t))
    if size == 0.0:
        return 1.0
    scale = np.maximum(np.maximum(np.abs(lower), np.abs(upper)), 1.0)
    solution = lsq_linear(G * scale, t, bounds=(np.asarray(lower) / scale,
                                                np.asarray(upper) / scale),
                          method="bvls", tol=1e-12)
    return 1.0 - float(np.linalg.norm(G @ (solution.x * scale) - t)) / size


def degradation_curve(
    case: DegradationCase | str,
    allocators: Sequence[str] = ("qp", "wls", "hqp", "redistributed", "pinv-clip"),
    levels: ArrayLike | None = None,
    pattern: str | int = "uniform",
    orientation: bool = True,
) -> pd.DataFrame:
    """Attained and attainable fractions of the path task against ``d``, per allocator.

    Parameters
    ----------
    case
        A :class:`DegradationCase` or the name of one in :data:`CASES`.
    allocators
        Registered allocator names.
    levels
        Efficiency levels ``d`` (default 1 -> 0 in steps of 0.05).
    pattern
        ``"uniform"`` or the index of the single thruster that weakens.
    orientation
        Include the priority-2 orientation task (when the case has one).

    Returns
    -------
    pandas.DataFrame
        Columns ``d``, ``allocator``, ``attained`` (fraction of the path task), ``residual``
        (largest absolute path residual), ``attainable`` (the best fraction within the bounds),
        ``status``.
    """
    case = get_case(case) if isinstance(case, str) else case
    levels_a = np.linspace(1.0, 0.0, 21) if levels is None else np.asarray(levels, float)
    n = case.vehicle.n_thrusters
    made = {name: al.get(name) for name in allocators}
    rows = []
    for level in levels_a:
        d = efficiency_pattern(n, level, pattern)
        problem = case.problem(d, orientation=orientation)
        path = problem.tasks[0]
        demand = path.target
        reference = best_fraction(path.G, demand, problem.lower, problem.upper)
        size = float(np.linalg.norm(demand))
        for name, allocator in made.items():
            result = allocator.allocate(problem)
            achieved = result.achieved["path"]
            rows.append({
                "d": float(level),
                "allocator": name,
                "attained": 1.0 - float(np.linalg.norm(achieved - demand)) / size,
                "residual": float(np.abs(achieved - demand).max()),
                "attainable": reference,
                "status": str(result.status),
            })
    return pd.DataFrame(rows)
