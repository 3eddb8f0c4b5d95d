"""``qp``: the prioritised weighted QP, any backend.

Weighted mode (default) minimises, over the forces within the effective bounds,

    sum_levels gamma^(L-1-j) sum_rows w_r (G_r f - t_r)^2  +  effort terms

(:mod:`varact.allocation.formulation`): one QP per control step. With ``path="hard"`` the
priority-1 tasks (and a law's priority-0 constraint rows) are equalities when attainable, and
otherwise the closest attainable values (status ``"task_infeasible"``), the other levels
weighted below them (:mod:`varact.allocation.staged`). The effort (``effort > 0``) makes the
solution unique and continuous in the data.

The effort prices commanded force once and is relative to the priority-1 block
(:mod:`varact.allocation.formulation`): a priority-1 task the limits allow is delivered in full
(to about ``effort`` relative, 1e-8 by default) for every ``d``, e.g. 150 of 150 kN of sway with
every tunnel thruster of the supply vessel at d = 0.25 or 0.2 (notebook 08). What weighted mode
still trades is between *levels*: when a lower level cannot be met together with the path task,
it pulls the path task off by about ``1 / gamma`` relative; use ``path="hard"`` or the
strict-priority ``hqp`` when that must not happen.

Backends: ``solver="daqp"`` (default, a persistent ``daqp.Model`` updated between steps, warm-
started from the previous active set), ``"quadprog"``, ``"proxsuite"`` (a persistent dense
ProxQP object), or any solver installed for qpsolvers (``"osqp"``, ``"clarabel"``, ...), see
:mod:`varact.allocation.backends`.
"""

from __future__ import annotations

from time import perf_counter
from typing import Any

import numpy as np

from varact._validation import as_finite_float
from varact.allocation.base import Allocator
from varact.allocation.constrained import (
    BackendAllocator,
    ConstrainedAllocator,
    ConvexSolution,
    SolveFailed,
    band_option,
)
from varact.allocation.formulation import (
    QPData,
    build_qp,
    objective_value,
    priority_row_factors,
)
from varact.allocation.hot_path import allocate_weighted
from varact.allocation.problem import AllocationProblem
from varact.allocation.result import AllocationResult
from varact.allocation.staged import solve_staged
from varact.errors import ValidationError

__all__ = ["PrioritisedQP"]


def _hard_levels(problem: AllocationProblem) -> int:
    """Return how many leading levels ``path="hard"`` holds (at least one).

    The constraint level (priority 0, e.g. law C''s no-lateral-force row) and the path level
    (priority 1).
    """
    return max(1, sum(1 for level in problem.levels if level <= 1))


class PrioritisedQP(BackendAllocator):
    """Prioritised weighted QP allocator (``qp``).

    Parameters
    ----------
    solver
        Backend name (see :func:`varact.allocation.backends.available_backends`).
    gamma
        Weight ratio between consecutive priority levels (>= 1).
    path
        ``"weighted"`` or ``"hard"`` (priority-1 tasks as equalities when attainable).
    effort
        Effort weight relative to the priority-1 block, > 0 (the effort prices commanded force
        and pulls a reachable priority-1 task off by about ``effort`` relative, see
        :mod:`varact.allocation.formulation`; default 1e-8).
    dead_zones, max_nodes
        See :class:`~varact.allocation.constrained.ConstrainedAllocator`.
    band
        Equality band of hard tasks, in normalised row units.
    solver_options
        Settings passed to the backend (e.g. ``{"eps_abs": 1e-9}`` for osqp).
    """

    name = "qp"
    #: whether allocate may take the hot path (set in __init__; False for old pickles)
    _hot = False

    def __init__(
        self,
        *,
        solver: str = "daqp",
        gamma: float = 1e3,
        path: str = "weighted",
        effort: float = 1e-8,
        dead_zones: str = "exact",
        max_nodes: int = 256,
        band: float = 1e-8,
        solver_options: dict[str, Any] | None = None,
    ) -> None:
        super().__init__(solver, solver_options, effort=effort, dead_zones=dead_zones,
                         max_nodes=max_nodes)
        value = as_finite_float("gamma", gamma)
        if value < 1:
            raise ValidationError("gamma", "a weight ratio >= 1", gamma)
        self.gamma = value
        if path not in ("weighted", "hard"):
            raise ValidationError("path", "'weighted' or 'hard'", path)
        self.path = path
        self.band = band_option(band)
        cls = type(self)
        #: weighted mode of this class or a subclass that changes none of what it replaces
        self._hot = (path == "weighted" and cls.solve is ConstrainedAllocator.solve
                     and cls.convex is PrioritisedQP.convex
                     and cls.factors is PrioritisedQP.factors
                     and cls.run_backend is ConstrainedAllocator.run_backend)

    def allocate(self, problem: AllocationProblem) -> AllocationResult:
        """Solve ``problem`` (see :meth:`Allocator.allocate`).

        Weighted mode takes the hot path (:mod:`varact.allocation.hot_path`) when the problem
        allows it: the same forces, fewer steps.
        """
        if self._hot and self._hot_path_applies(problem):
            return self._allocate_hot(problem, allocate_weighted)
        return Allocator.allocate(self, problem)

    def factors(self, problem: AllocationProblem) -> np.ndarray:
        """Row factors of the weighted objective (0 on priority-1 rows when ``path="hard"``)."""
        cached = self._factors
        if cached is not None and cached[0] is problem:
            return cached[1]
        if self.path == "hard":
            factors = priority_row_factors(problem, self.gamma,
                                           range(_hard_levels(problem), len(problem.levels)))
        else:
            factors = priority_row_factors(problem, self.gamma)
        self._factors = (problem, factors)
        return factors

    def build(self, problem: AllocationProblem) -> QPData:
        """Return the QP solved for ``problem`` (the optimistic one in hard mode)."""
        factors = self.factors(problem)
        if self.path == "hard":
            rows = np.flatnonzero(
                problem.held[: problem.level_rows[_hard_levels(problem) - 1].stop])
            return build_qp(
                problem,
                factors,
                self.effort,
                hard_rows=rows,
                band=self.band,
                description="qp hard: priority 1 as equalities",
            )
        return build_qp(problem, factors, self.effort, description="qp weighted")

    def convex(self, problem, lo_x, hi_x) -> ConvexSolution | None:  # noqa: D102
        factors = self.factors(problem)
        if self.path == "weighted":
            if self.need_key:  # dead-zone search: build once, change only the bounds
                qp = self.bounded_qp(lambda: build_qp(problem, factors, self.effort), lo_x, hi_x)
            else:  # one solve: the hot path of the control loop
                start = perf_counter()
                qp = build_qp(problem, factors, self.effort, lo_x=lo_x, hi_x=hi_x)
                self._build_time += perf_counter() - start
            solution = self.run_backend(self.backend, qp)
            if solution.status == "failed":
                raise SolveFailed(f"{self.solver_name} returned no solution")
            if not solution.ok:
                return None
            x = solution.x
            if not self.need_key:
                return ConvexSolution(x, ())
            return ConvexSolution(x, (objective_value(problem, x, factors, self.effort),))
        timer = [0.0]
        outcome = solve_staged(
            problem,
            self._stage_run(),
            _hard_levels(problem),
            factors,
            self.effort,
            lo_x,
            hi_x,
            band=self.band,
            timer=timer,
        )
        self._build_time += timer[0]
        if outcome.failed:
            raise SolveFailed(f"{self.solver_name} returned no solution")
        x = outcome.x
        hard = _hard_levels(problem)
        names = tuple(t.name for t in problem.tasks if t.priority <= problem.levels[hard - 1])
        names = names if outcome.infeasible_levels else ()
        if not self.need_key:
            return ConvexSolution(x, (), names)
        top = slice(0, problem.level_rows[hard - 1].stop)
        r = problem.Gs[top] @ x - problem.ts[top]
        key = (
            float(problem.row_weights[top] @ (r * r)),
            objective_value(problem, x, factors, self.effort),
        )
        return ConvexSolution(x, key, names)
