"""Shared machinery of the constrained allocators (``qp``, ``hqp``, ``wls``).

A constrained allocator only says how to solve the *convex* problem for given bounds on the
reduced scaled forces (:meth:`ConstrainedAllocator.convex`); this module adds

- dead zones, by :func:`~varact.allocation.deadzone.branch_and_bound` over that convex solve;
- lost forces held at zero (the problem removes them from the variables);
- snapping to bounds, timing, status, and the fallback when the solver fails.
"""

from __future__ import annotations

from abc import abstractmethod
from collections import Counter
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
from varact.allocation.solution_check import (
    FEASIBILITY_TOL,
    KKT_TOL,
    suboptimality_bound,
    violation,
)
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
    _presolved: tuple[Any, Array | None, str, int] | None = None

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
        #: points rejected by the solution check, per backend (see :meth:`run_backend`)
        self.rejected: Counter[str] = Counter()
        self._notes: list[str] = []
        #: the hot path's answer to the first QP of the next solve (see :meth:`_solve_checked`)
        self._presolved: tuple[Any, Array | None, str, int] | None = None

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
            qp = QPData(qp.H, qp.h, lo, hi, qp.C, qp.cl, qp.cu, qp.nx, qp.split, qp.description,
                        qp.offset)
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
            if backend.name == "quadprog":
                return BackendSolution(None, "failed")
            return self.run_backend(self._second, qp)

        run.second_opinion = second_opinion  # type: ignore[attr-defined]
        return run

    def run_backend(self, backend, qp: QPData) -> BackendSolution:
        """Call ``backend`` on ``qp``, check the point, and snap it to the bounds.

        A point outside the bounds or the constraints (beyond
        :data:`~varact.allocation.solution_check.FEASIBILITY_TOL`) is never clipped into
        place: it is rejected. So is, from an approximate backend (``backend.exact`` False), a
        point whose KKT residual exceeds :data:`~varact.allocation.solution_check.KKT_TOL`.
        A rejected point gets the exact second opinion (quadprog) on the same QP; the
        rejection is counted in :attr:`rejected` and reported in the result's notes.
        """
        solution = self._solve_checked(backend, qp)
        if solution.x is not None:
            if self._exact_snap or qp.split.size > 0:
                solution.x = qp.x_from_y(snap(solution.x, qp.lo, qp.hi))
            # else: the guard in Allocator.allocate clips the forces to the bounds
        return solution

    def _solve_checked(self, backend, qp: QPData) -> BackendSolution:
        presolved = self._presolved
        if presolved is not None and presolved[0] is backend:
            # the hot path (varact.allocation.hot_path) solved this very QP and did not take
            # its answer: judge that answer here rather than solve again (which would also
            # move the solver's warm start away from what the general path alone would do)
            self._presolved = None
            solution = BackendSolution(presolved[1], presolved[2], presolved[3])
        else:
            start = perf_counter()
            try:
                solution = backend.solve(qp.H, qp.h, qp.lo, qp.hi, qp.C, qp.cl, qp.cu)
            except SolverError as exc:  # the backend raised: this allocator's fallback
                raise SolveFailed(str(exc)) from exc
            finally:
                self._solve_time += perf_counter() - start
        self._solves += 1
        exact = getattr(backend, "exact", True)
        if solution.x is None:
            if exact:
                return solution
            # an approximate backend stopped by its budget (or wrongly calling a stage
            # infeasible): the exact second opinion decides
            reason = f"{solution.status} within its budget"
        else:
            reason = _rejection(backend, qp, solution.x)
        if reason is None:
            return solution
        self.rejected[backend.name] += 1
        if backend.name == "quadprog":
            self._notes.append(f"quadprog point rejected ({reason})")
            return BackendSolution(None, "failed", solution.iterations)
        if self._second is None:
            self._second = QuadprogBackend()
        second = self._solve_checked(self._second, qp)
        if second.ok:
            self._notes.append(
                f"{backend.name} point rejected ({reason}): quadprog's solution used"
            )
        return second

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
        self._notes = notes = list(problem.notes) if problem.notes else []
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
                notes=tuple(dict.fromkeys(notes)),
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
            notes=tuple(dict.fromkeys(notes)),
            info=info,
        )


def band_option(band: object) -> float:
    """The ``band`` option of ``qp`` / ``hqp``: a finite half-width in (0, 0.1] (row units)."""
    value = as_finite_float("band", band)
    if not 0.0 < value <= 0.1:
        raise ValidationError(
            "band", "an equality band half-width in (0, 0.1] (normalised row units)", band,
            "The default 1e-8 is a round-off tolerance; a band of 0 cannot absorb round-off.",
        )
    return value


def reg_option(reg: object) -> float:
    """The ``reg`` option of ``hqp``: a relative regularisation in [0, 1e-2]."""
    value = as_finite_float("reg", reg)
    if not 0.0 <= value <= 1e-2:
        raise ValidationError(
            "reg", "a relative regularisation in [0, 0.01] (default 1e-8)", reg,
            "It only makes the residual stages' solutions unique; larger values bias them.",
        )
    return value


def _rejection(backend, qp: QPData, y) -> str | None:
    """Why the point ``y`` a backend returned for ``qp`` is not acceptable, or None."""
    worst = violation(y, qp.lo, qp.hi, qp.C, qp.cl, qp.cu)
    if worst > FEASIBILITY_TOL:
        return f"violates its bounds or constraints by {worst:.1e}"
    if not getattr(backend, "exact", True):
        excess = suboptimality_bound(qp.H, qp.h, y, qp.lo, qp.hi, qp.C, qp.cl, qp.cu)
        value = 0.5 * float(y @ qp.H @ y) + float(qp.h @ y) + qp.offset
        scale = max(value, 1e-14 * (1.0 + abs(qp.offset)))
        if not excess <= KKT_TOL * scale:
            return (f"KKT conditions: objective may exceed the optimum by {excess / scale:.1e} "
                    f"relative > {KKT_TOL:g}")
    return None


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
        #: buffers of the hot path per problem structure (:mod:`varact.allocation.hot_path`),
        #: and the last structure used with its plan
        self._plans: dict[tuple[Any, ...], Any] = {}
        self._last_plan: tuple[Any, Any] = (None, None)

    def _allocate_hot(self, problem: AllocationProblem, kernel) -> AllocationResult:
        """``kernel(self, problem)`` (:mod:`varact.allocation.hot_path`), else the general path.

        The kernel returns a result, or what the backend answered to the first QP when the
        hot path does not take it (that answer is then judged by the general path, which
        does not solve that QP again), or None.
        """
        try:
            answer = kernel(self, problem)
        except Exception:  # noqa: BLE001 - the general path decides (and reports)
            answer = None
        if type(answer) is AllocationResult:  # the kernels build exactly this class
            return answer
        return self._allocate_answered(problem, answer)

    def _allocate_answered(self, problem: AllocationProblem, answer: tuple[Any, ...]
                           ) -> AllocationResult:
        """The general path on ``problem``, taking ``answer`` as the backend's to its first QP.

        ``answer`` is ``(backend, x, status, iterations)`` from a step that solved that QP
        already (the controller's fused step, :mod:`varact.allocation.fused`).
        """
        self._presolved = answer
        try:
            return Allocator.allocate(self, problem)
        finally:
            self._presolved = None

    def _hot_path_applies(self, problem: AllocationProblem) -> bool:
        """True when ``problem`` may take the hot path (:mod:`varact.allocation.hot_path`).

        A varact problem without dead zones or L1 effort, with some free force, solved by an
        exact backend; the subclass must not override what the hot path stands in for.
        """
        return (type(problem) is AllocationProblem and not problem.has_dead_zones
                and not problem.has_linear_effort and len(problem.free) > 0
                and getattr(self.backend, "exact", False))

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
        state["_plans"] = {}
        state["_last_plan"] = (None, None)
        state["_presolved"] = None
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__dict__.update(state)
        self.backend = make_backend(self.solver_name, **self._solver_options)

    def _run(self, qp: QPData):
        return self.run_backend(self.backend, qp)

    def _stage_run(self):
        return self.stage_runner(self.backend)
