"""What an allocator returns: forces, what they achieve, and how they were found."""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property
from typing import Any

import numpy as np
from numpy.typing import NDArray

from varact.allocation.problem import AllocationProblem

__all__ = ["AllocationResult", "Status"]

Array = NDArray[np.float64]


class Status:
    """Status strings of an :class:`AllocationResult`, from best to worst.

    - ``OPTIMAL``: the allocator's problem was solved as specified.
    - ``TASK_INFEASIBLE``: a hard task (``qp`` with ``path="hard"``, or a level of ``hqp``)
      was not attainable within the limits; the closest attainable value was used instead
      (:attr:`AllocationResult.infeasible_tasks` names the tasks).
    - ``WORK_LIMIT``: the dead-zone search stopped at its node limit; the forces respect every
      constraint but may not be the exact optimum.
    - ``FALLBACK``: the solver failed; the forces come from the fallback
      (:attr:`AllocationResult.fallback` says which).
    """

    OPTIMAL = "optimal"
    TASK_INFEASIBLE = "task_infeasible"
    WORK_LIMIT = "work_limit"
    FALLBACK = "fallback"

    ORDER = (OPTIMAL, TASK_INFEASIBLE, WORK_LIMIT, FALLBACK)

    @classmethod
    def worst(cls, *statuses: str) -> str:
        """Return the most severe of ``statuses``."""
        return max(statuses, key=cls.ORDER.index)


@dataclass(eq=False)
class AllocationResult:
    """Forces and a report on how they relate to the problem.

    The masks and per-task values are computed on first access, so that an allocation in the
    control loop costs only what it uses.

    Attributes
    ----------
    forces : ndarray, shape (n,)
        Commanded forces (N); always finite.
    problem : AllocationProblem
        The problem they solve.
    status : str
        One of :class:`Status`.
    allocator : str
        Registered name of the allocator.
    solver : str
        Backend that produced the forces (``"none"`` for closed-form allocators).
    build_time, solve_time : float
        Seconds spent forming the solver data and solving (including any re-solves).
    infeasible_tasks : tuple of str
        Hard / higher-priority tasks that were not attainable.
    fallback : str or None
        ``"lsq_linear"`` or ``"previous_clipped"`` when the solver failed.
    notes : tuple of str
        Human-readable remarks (rank switch, work limit, rate-limit conflicts, ...).
    info : dict
        Allocator-specific extras (iterations, nodes explored, kept levels, ...).
    """

    forces: Array
    problem: AllocationProblem
    status: str = Status.OPTIMAL
    allocator: str = ""
    solver: str = "none"
    build_time: float = 0.0
    solve_time: float = 0.0
    infeasible_tasks: tuple[str, ...] = ()
    fallback: str | None = None
    notes: tuple[str, ...] = ()
    info: dict[str, Any] = field(default_factory=dict)

    @property
    def ok(self) -> bool:
        """True unless the fallback was used."""
        return self.status != Status.FALLBACK

    @cached_property
    def achieved(self) -> dict[str, Array]:
        """Task name -> achieved value ``G f`` of that task."""
        return {t.name: t.G @ self.forces for t in self.problem.tasks}

    @cached_property
    def residual(self) -> dict[str, Array]:
        """Task name -> residual ``G f - target`` of that task."""
        return {t.name: t.G @ self.forces - t.target for t in self.problem.tasks}

    def residual_norm(self, name: str) -> float:
        """Euclidean norm of the residual of task ``name``."""
        return float(np.linalg.norm(self.residual[name]))

    def _tolerance(self) -> Array:
        return 1e-9 * np.maximum(self.problem.force_scale, 1.0)

    @cached_property
    def saturated(self) -> NDArray[np.bool_]:
        """Forces at a saturation bound (``lower`` or ``upper``)."""
        p = self.problem
        tol = self._tolerance()
        return (self.forces >= p.upper - tol) | (self.forces <= p.lower + tol)

    @cached_property
    def rate_limited(self) -> NDArray[np.bool_]:
        """Forces held by the rate limit (at an effective bound tighter than saturation)."""
        p = self.problem
        tol = self._tolerance()
        at_hi = (self.forces >= p.hi - tol) & (p.hi < p.upper - tol)
        at_lo = (self.forces <= p.lo + tol) & (p.lo > p.lower + tol)
        return at_hi | at_lo

    @cached_property
    def off(self) -> NDArray[np.bool_]:
        """Forces exactly zero."""
        return self.forces == 0.0

    @cached_property
    def in_dead_zone(self) -> NDArray[np.bool_]:
        """Forces strictly inside their dead zone (``0 < |f| < z``): they produce no thrust."""
        magnitude = np.abs(self.forces)
        zones = self.problem.dead_zones
        return (magnitude > 0) & (magnitude < zones * (1 - 1e-9))

    @cached_property
    def effective(self) -> Array:
        """Useful force ``d_i f_i`` (N) when the problem has efficiencies, else the forces."""
        eff = self.problem.efficiency
        return self.forces.copy() if eff is None else eff * self.forces

    def summary(self) -> str:
        """One line: allocator, status, solver, residual norms."""
        parts = ", ".join(f"{name}: {self.residual_norm(name):.3g}" for name in self.residual)
        return (
            f"{self.allocator} [{self.solver}] {self.status}; residuals {parts}; "
            f"{1e6 * (self.build_time + self.solve_time):.1f} us"
        )
