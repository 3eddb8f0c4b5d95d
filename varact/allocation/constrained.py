"""Shared machinery of the constrained allocators (``qp``, ``hqp``, ``wls``).

A constrained allocator only says how to solve the *convex* problem for given bounds on the
reduced scaled forces (:meth:`ConstrainedAllocator.convex`); this module adds

- dead zones, by :func:`~varact.allocation.deadzone.branch_and_bound` over that convex solve;
- lost forces held at zero (the problem removes them from the variables);
- snapping to bounds, timing, status, and the fallback when the solver fails.
"""

from __future__ import annotations

from abc import abstractmethod
from dataclasses import dataclass
from time import perf_counter
from typing import Any

import numpy as np
from numpy.typing import NDArray

from varact._validation import as_finite_float
from varact.allocation.backends import BackendSolution, QuadprogBackend, make_backend
from varact.allocation.base import Allocator
from varact.allocation.deadzone import branch_and_bound
from varact.allocation.fallback import fallback_forces
from varact.allocation.formulation import QPData
from varact.allocation.problem import AllocationProblem
from varact.allocation.result import AllocationResult, Status
from varact.errors import SolverError, ValidationError

__all__ = ["ConstrainedAllocator", "ConvexSolution", "SolveFailed", "snap"]

Array = NDArray[np.float64]


class SolveFailed(Exception):
    """Raised inside a convex solve when the backend fails (not: is infeasible)."""


@dataclass
class ConvexSolution:
    """A solution of the convex problem for one set of bounds.

    Attributes
    ----------
    x : ndarray
        Reduced scaled forces.
    key : tuple of float
        Objective value(s), compared lexicographically by the dead-zone search.
    infeasible_tasks : tuple of str
        Hard tasks that were not attainable.
    """

    x: Array
    key: tuple[float, ...]
    infeasible_tasks: tuple[str, ...] = ()


def snap(y: Array, lo: Array, hi: Array, tol: float = 1e-11, exact: bool = True) -> Array:
    """Clip ``y`` to the bounds and (``exact``) snap values within ``tol`` of a bound onto it.

    Snapping makes "off" (``lo = hi = 0``) and the split parts of L1-weighted forces exactly 0.
    """
    y = np.minimum(np.maximum(y, lo), hi)
    if not exact:
        return y
    y = np.where(y - lo <= tol, lo, y)
    return np.where(hi - y <= tol, hi, y)


class ConstrainedAllocator(Allocator):
    """Base of the allocators that respect bounds, rate limits and dead zones.

    Parameters
    ----------
    effort
        Relative effort weight (see :mod:`varact.allocation.formulation`), > 0.
    dead_zones
        ``"exact"`` (branch and bound) or ``"ignore"`` (the convex relaxation; the guard's
        output may then lie inside a dead zone).
    max_nodes
        Work bound of the dead-zone search (convex solves).
    """

    solver_name = "none"

    def __init__(self, *, effort: float = 1e-3, dead_zones: str = "exact", max_nodes: int = 256):
        super().__init__()
        value = as_finite_float("effort", effort)
        if value <= 0:
            raise ValidationError(
                "effort", "a relative effort weight > 0 (it makes the solution unique)", effort
            )
        self.effort = value
        if dead_zones not in ("exact", "ignore"):
            raise ValidationError("dead_zones", "'exact' or 'ignore'", dead_zones)
        self.dead_zone_mode = dead_zones
        if isinstance(max_nodes, bool) or not isinstance(max_nodes, (int, np.integer)):
            raise ValidationError("max_nodes", "an integer >= 1", max_nodes)
        if max_nodes < 1:
            raise ValidationError("max_nodes", "an integer >= 1", max_nodes)
        self.max_nodes = int(max_nodes)
        self._build_time = 0.0
        self._solve_time = 0.0
        self._solves = 0
        self._exact_snap = True
        self.prepared: QPData | None = None
        self._second: QuadprogBackend | None = None
        self._factors: tuple[AllocationProblem, Array] | None = None
        #: whether convex() must compute the objective key (only the dead-zone search needs it)
        self.need_key = True

    # -------------------------------------------------------------- to implement
    @abstractmethod
    def convex(self, problem: AllocationProblem, lo_x: Array, hi_x: Array) -> ConvexSolution | None:
        """Solve the convex problem with bounds ``lo_x <= x <= hi_x``; None if infeasible.

        Raises :class:`SolveFailed` when the backend fails.
        """

    # -------------------------------------------------------------- helpers
    def bounded_qp(self, build, lo_x: Array, hi_x: Array) -> QPData:
        """Return the QP for bounds ``lo_x, hi_x``, building it once per problem.

        ``build()`` builds the QP with the problem's bounds; across the nodes of the dead-zone
        search only the bounds change, so the data is reused and only the bounds are replaced.
        """
        start = perf_counter()
        qp = self.prepared
        if qp is None:
            qp = build()
            if self.need_key:
                self.prepared = qp
        if qp.lo is not lo_x or qp.hi is not hi_x:
            lo, hi = qp.y_bounds(lo_x, hi_x)
            qp = QPData(qp.H, qp.h, lo, hi, qp.C, qp.cl, qp.cu, qp.nx, qp.split, qp.description)
        self._build_time += perf_counter() - start
        return qp

    def stage_runner(self, backend):
        """A ``run(qp)`` callable for :func:`~varact.allocation.staged.solve_staged`.

        It carries a ``second_opinion`` (quadprog, exact) used when the backend rejects a stage
        that is feasible by construction.
        """

        def run(qp: QPData) -> BackendSolution:
            return self.run_backend(backend, qp)

        def second_opinion(qp: QPData) -> BackendSolution:
            if self._second is None:
                self._second = QuadprogBackend()
            return self.run_backend(self._second, qp)

        run.second_opinion = second_opinion  # type: ignore[attr-defined]
        return run

    def run_backend(self, backend, qp: QPData) -> BackendSolution:
        """Call ``backend`` on ``qp``, timing it and snapping the solution to the bounds."""
        start = perf_counter()
        try:
            solution = backend.solve(qp.H, qp.h, qp.lo, qp.hi, qp.C, qp.cl, qp.cu)
        except SolverError as exc:  # the backend raised: this allocator's fallback handles it
            raise SolveFailed(str(exc)) from exc
        finally:
            self._solve_time += perf_counter() - start
        self._solves += 1
        if solution.x is not None:
            if self._exact_snap or qp.split.size > 0:
                solution.x = qp.x_from_y(snap(solution.x, qp.lo, qp.hi))
            # else: the guard in Allocator.allocate clips the forces to the bounds
        return solution

    # -------------------------------------------------------------- solve
    def solve(self, problem: AllocationProblem) -> AllocationResult:  # noqa: D102
        self._build_time = 0.0
        self._solve_time = 0.0
        self._solves = 0
        use_bnb = problem.has_dead_zones and self.dead_zone_mode == "exact"
        self._exact_snap = use_bnb
        self.need_key = use_bnb
        self.prepared = None  # a QP built once per problem, reused across dead-zone nodes
        self._factors = None  # per-call cache of the row factors (never reused across calls)
        notes = list(problem.notes) if problem.notes else []
        status = Status.OPTIMAL
        info: dict[str, object] = {}
        nx = problem.free.size
        try:
            if nx == 0:
                solution = ConvexSolution(np.zeros(0), (0.0,))
            elif use_bnb:
                zones = problem.dead_zones[problem.free] / problem.scale_x
                failures: list[str] = []

                def node(lo: Array, hi: Array) -> ConvexSolution | None:
                    try:
                        return self.convex(problem, lo, hi)
                    except SolveFailed as exc:  # an unsolvable node is dropped, and reported
                        failures.append(str(exc))
                        return None

                outcome = branch_and_bound(
                    node,
                    problem.lo_x,
                    problem.hi_x,
                    zones,
                    max_nodes=self.max_nodes,
                )
                info["nodes"] = outcome.nodes
                notes.extend(outcome.notes)
                if failures:
                    info["failed_nodes"] = len(failures)
                    notes.append(f"{len(failures)} dead-zone node(s) failed to solve: dropped")
                solution = outcome.solution
                if outcome.hit_limit:
                    status = Status.WORK_LIMIT
                    notes.append(
                        f"dead-zone search stopped at its work limit ({self.max_nodes} nodes): "
                        "best admissible solution found so far"
                    )
                if solution is None:
                    raise SolveFailed("no admissible dead-zone solution found")
            else:
                solution = self.convex(problem, problem.lo_x, problem.hi_x)
                if solution is None:
                    raise SolveFailed("the convex problem is infeasible")
        except SolveFailed as exc:  # counted by Allocator.allocate
            forces, which = fallback_forces(problem)
            notes.append(f"{self.solver_name} failed ({exc}); forces from the fallback ({which})")
            return AllocationResult(
                forces,
                problem,
                status=Status.FALLBACK,
                allocator=self.name,
                solver=self.solver_name,
                build_time=self._build_time,
                solve_time=self._solve_time,
                fallback=which,
                notes=tuple(notes),
                info={"solves": self._solves, **info},
            )
        if solution.infeasible_tasks:
            status = Status.worst(status, Status.TASK_INFEASIBLE)
            notes.append(
                "not attainable within the limits, closest attainable used: "
                + ", ".join(solution.infeasible_tasks)
            )
        forces = problem.forces_from_scaled(solution.x)
        info["solves"] = self._solves
        return AllocationResult(
            forces,
            problem,
            status=status,
            allocator=self.name,
            solver=self.solver_name,
            build_time=self._build_time,
            solve_time=self._solve_time,
            infeasible_tasks=solution.infeasible_tasks,
            notes=tuple(notes),
            info=info,
        )


class BackendAllocator(ConstrainedAllocator):
    """A constrained allocator that solves its QPs with one persistent backend (``qp``, ``hqp``).

    Parameters
    ----------
    solver
        Backend name (see :func:`varact.allocation.backends.available_backends`).
    solver_options
        Settings passed to the backend.
    effort, dead_zones, max_nodes
        As for :class:`ConstrainedAllocator`.
    """

    def __init__(self, solver: str, solver_options: dict[str, Any] | None = None, *,
                 effort: float = 1e-3, dead_zones: str = "exact", max_nodes: int = 256):
        super().__init__(effort=effort, dead_zones=dead_zones, max_nodes=max_nodes)
        self._solver_options = dict(solver_options or {})
        self.backend = make_backend(solver, **self._solver_options)
        self.solver_name = self.backend.name

    def reset(self) -> None:
        """Drop the persistent solver objects (warm starts) and start afresh."""
        self.backend = make_backend(self.solver_name, **self._solver_options)

    def __getstate__(self) -> dict[str, Any]:
        """Pickle without the solver objects (C extensions); they are rebuilt on load."""
        state = self.__dict__.copy()
        state["backend"] = None
        state["_second"] = None
        state["prepared"] = None
        state["_factors"] = None
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__dict__.update(state)
        self.backend = make_backend(self.solver_name, **self._solver_options)

    def _run(self, qp: QPData):
        return self.run_backend(self.backend, qp)

    def _stage_run(self):
        return self.stage_runner(self.backend)
