"""``qp``'s weighted QP straight from the guidance selections: the controller's fused step.

Within one task structure and one efficiency vector ``d`` a controller's problem has
``G = S M^-1 A`` and ``t = y_d + S M^-1 n`` (``S`` the stacked task selections, ``y_d`` their
targets, ``n`` the bias). :class:`FusedWeighted` goes from ``S``, ``y_d``, ``n`` and the
previous command to the forces with the floating-point operations of
:meth:`ProblemWorkspace.refill <varact.control.workspace.ProblemWorkspace.refill>` followed by
the hot path of ``qp`` (:func:`~varact.allocation.hot_path.allocate_weighted`), so the forces
are the same to the last bit, but without an :class:`AllocationProblem` or a result object:

- the rows, targets, squared rows and ``h_ref`` into buffers of the builder's layout;
- no division by the power of two near ``max |Gs|`` the problem applies to its rows and
  targets: every term of ``H``, ``h``, ``h_ref`` and the effort curvature is quadratic in them,
  so that exact scaling cancels (the fused step takes task scales where it is exact: ``h_ref``
  between 1e-200 and 1e200, else the general path);
- the rate-limit window, the bound check of the solver's answer and the guard's clip in Python
  floats (the same operations);
- a lost thruster (``d_i = 0``) fixed at the admissible value of its window nearest to 0 and
  the QP on the free columns, as :meth:`AllocationProblem._refresh
  <varact.allocation.AllocationProblem._refresh>` does.

Bit-identity matters here beyond tidiness: with its small relative effort (1e-8) the weighted
QP of a vehicle with more forces than task rows is steered in its null space by that effort,
so a round-off change in ``H`` can move the forces by far more than round-off and a closed
loop then drifts apart.

Whatever is unusual goes back to the caller, which takes the general path: a non-finite or
huge target, a task scale out of range, a pinned rate-limit window, a solver answer that is not
optimal or lies outside its bounds (never clipped into place: the general path judges that
same answer, see :meth:`FusedWeighted.allocate`).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

from varact.allocation.formulation import EFFORT_FLOOR
from varact.allocation.hot_path import WeightedPlan
from varact.allocation.problem import AllocationProblem, _nearest_to_zero
from varact.allocation.solution_check import FEASIBILITY_TOL

__all__ = ["FusedWeighted"]

Array = NDArray[np.float64]

#: task scales (``h_ref`` unnormalised) the fused step takes; others take the general path
_SCALE_RANGE = (1e-200, 1e200)
#: largest ``max |t| / sqrt(h_ref)`` the fused step takes (the general path refuses targets
#: above 1e100 times ``max |Gs|``)
_TARGET_RANGE = 1e50

_add, _multiply, _subtract = np.add, np.multiply, np.subtract
#: ``np.dot`` without its ``__array_function__`` dispatch (the same C function, the same BLAS
#: calls: every operand here is an ndarray)
_dot = getattr(np.dot, "_implementation", np.dot)


class FusedWeighted:
    """``qp`` weighted for one task structure and one ``d``: from ``S``, ``y_d``, bias, previous.

    Build it with :meth:`for_problem` (None when the fused step does not apply).

    Parameters
    ----------
    allocator
        The ``qp`` allocator (weighted, on its hot path).
    problem
        The first problem of the structure (built by the general builder): limits, weights,
        efficiencies, force scale.
    M_inv, M_inv_A
        ``M^-1`` (r x r) and ``M^-1 A`` (r x n), fixed for the object's life.
    """

    __slots__ = ("G", "Gs", "GsT", "H", "K", "MinvA", "all_free", "allocator", "diag", "e_mu",
                 "fixed", "free", "free_list", "g", "hi", "hi_bound", "hi_x", "lo", "lo_bound",
                 "lo_x", "lost", "n", "norms", "nx", "plan", "row_weights", "neg_Minv", "s",
                 "s_list", "scalar", "squares", "squares_top", "steps", "target", "term", "uniform",
                 "zones")

    def __init__(self, allocator: Any, problem: AllocationProblem, M_inv: Array,
                 M_inv_A: Array) -> None:
        n = problem.n
        m = problem.G.shape[0]
        free = problem.free
        nx = free.size
        self.allocator = allocator
        self.n, self.nx = n, nx
        #: the free forces (the others are lost: fixed at their admissible value nearest 0)
        self.free = free
        self.all_free = nx == n
        self.free_list = free.tolist()
        self.lost = np.flatnonzero(problem.lost).tolist() if not self.all_free else []
        self.fixed = problem.fixed_forces.tolist()  # without a rate limit they stay put
        self.neg_Minv, self.MinvA = -M_inv, M_inv_A
        s = problem.scale_x
        self.s = s
        self.s_list = s.tolist()
        # the arrays of the refilled problem, in the layout the builder gives them
        self.G = np.empty((m, n))
        self.term = np.empty(m)
        self.target = np.empty(m)
        self.Gs = np.empty((m, nx))
        self.squares = np.empty((m, nx))
        self.norms = np.empty(m)
        self.row_weights = problem.row_weights
        #: the hot path's plan of this structure (the same buffers and constants)
        self.plan = plan = WeightedPlan(problem, allocator.gamma, allocator.effort)
        #: H (first rows) and h (last row) in one buffer, scaled by one product
        self.K = np.empty((nx + 1, nx))
        self.H, self.g = self.K[:nx], self.K[nx]
        self.diag = self.H.reshape(-1)[:: nx + 1]
        self.scalar = np.empty(())
        self.GsT = self.Gs.T
        self.squares_top = self.squares if plan.whole_top else self.squares[plan.top]
        e_x = problem.e_x.copy()
        self.uniform = e_x.tolist() == plan.ones
        self.e_mu = e_x  # the effort weights (times mu per step into plan.effort_diag)
        limits = problem._limits
        #: per force: rate-limit step (N), lower and upper bound (N), force scale (N)
        self.steps = None if limits.step is None else tuple(zip(
            limits.step.tolist(), limits.lower.tolist(), limits.upper.tolist(),
            problem.force_scale.tolist(), strict=True))
        self.zones = problem.dead_zones.tolist()
        self.lo, self.hi = problem.lo.tolist(), problem.hi.tolist()
        self.lo_x, self.hi_x = problem.lo_x.tolist(), problem.hi_x.tolist()
        self.lo_bound, self.hi_bound = problem.lo_x.copy(), problem.hi_x.copy()

    @classmethod
    def for_problem(cls, allocator: Any, problem: AllocationProblem, M_inv: Array,
                    M_inv_A: Array) -> FusedWeighted | None:
        """The fused step for ``problem``'s structure, or None when it does not apply.

        It applies to ``qp`` weighted on its hot path (its own class, an exact backend with
        DAQP's stacked call) and a problem with efficiencies, some free force and no dead zone,
        L1 effort or preferred force. Lost forces (``d_i = 0``) are fixed at their admissible
        value nearest to 0, as the problem fixes them.
        """
        from varact.allocation.qp import PrioritisedQP

        if type(allocator).allocate is not PrioritisedQP.allocate or not allocator._hot:
            return None
        if not allocator._hot_path_applies(problem):
            return None
        if problem.efficiency is None or problem.has_preferred or problem.G.shape[0] == 0:
            return None
        if getattr(allocator.backend, "solve_stacked", None) is None:
            return None
        return cls(allocator, problem, M_inv, M_inv_A)

    def rebase(self, problem: AllocationProblem, M_inv_A: Array) -> bool:
        """Take the problem's new efficiencies (same lost set) and ``M^-1 A``.

        False when the fused step no longer applies (an L1 effort on a free force).
        """
        if problem.has_linear_effort:
            return False
        self.MinvA = M_inv_A
        e_x = problem.e_x.copy()
        self.uniform = e_x.tolist() == self.plan.ones
        self.e_mu = e_x
        return True

    def allocate(self, S: Array, y: Array, bias: Array, previous: Array | None
                 ) -> tuple[Array, Array] | tuple[Any, ...] | None:
        """The forces for this step, or what the general path needs to decide.

        Parameters
        ----------
        S, y
            The tasks' selections (m x r) and targets (m,), stacked in priority order.
        bias
            The bias ``n`` (r,).
        previous
            The previous command (N) (n,), for the rate-limit window.

        Returns
        -------
        ``(forces, residual)`` (N, and ``G f - t`` in priority order); or ``None`` when the
        general path must take this step from the start; or ``(backend, x, status,
        iterations)``, the solver's answer the general path must judge (it does not solve
        that QP again, see :meth:`~varact.allocation.constrained.BackendAllocator._allocate_hot`).
        """
        G, target, Gs, squares = self.G, self.target, self.Gs, self.squares
        # the builder's rows: G = S M^-1 A, t = y_d + S (M^-1 n), kept negated (-t, exactly)
        _dot(S, self.MinvA, G)
        _dot(S, _dot(self.neg_Minv, bias), self.term)  # -(S M^-1 n)
        _subtract(self.term, y, target)  # -t
        targets = target.tolist()
        if not math.isfinite(sum(targets)):
            return None  # the refill refuses it (GuidanceError)
        # the problem's scaled rows, without the power of two (it cancels exactly)
        if self.all_free:
            _multiply(G, self.s, Gs)
        else:  # the free columns (AllocationProblem._refresh)
            G.take(self.free, 1, Gs)
            _multiply(Gs, self.s, Gs)
        _multiply(Gs, Gs, squares)
        norms = _add.reduce(squares, 1, None, self.norms)
        h_ref = float(_dot(self.row_weights, norms)) / self.nx
        if not _SCALE_RANGE[0] < h_ref < _SCALE_RANGE[1]:
            return None
        limit = _TARGET_RANGE * math.sqrt(h_ref)
        if not (-limit <= min(targets) and max(targets) <= limit):
            return None
        # the hot path's weighted QP (varact.allocation.hot_path.allocate_weighted)
        plan = self.plan
        allocator = self.allocator
        curvature = _dot(plan.rho_top, self.squares_top, plan.curvature).tolist()
        largest = max(curvature)  # effort_scale, on the rows of this buffer
        scale = max(min(curvature), EFFORT_FLOOR * largest) if largest > 0 else h_ref
        mu = allocator.effort * scale
        Gw, H, g, diag = plan.Gw, self.H, self.g, self.diag
        _multiply(Gs, plan.rho, Gw)
        _dot(self.GsT, Gw, H)
        scalar = self.scalar  # a 0-d operand: no conversion of a Python float per call
        scalar[()] = mu
        if self.uniform:
            _add(diag, scalar, diag)
        else:
            _multiply(self.e_mu, scalar, plan.effort_diag)
            _add(diag, plan.effort_diag, diag)
        _dot(plan.GwT, target, g)  # -(Gw^T t): negating a product and a sum is exact
        top = h_ref * plan.scale
        inv = 1.0 / top if top > 0 else 1.0
        scalar[()] = inv
        _multiply(self.K, scalar, self.K)  # H * inv and (Gw^T t) * -inv in one product
        fixed = self.fixed  # the lost forces (none when every force is free)
        if self.steps is not None:  # the rate-limit window within the bounds, in Python floats
            window = _rate_window(previous.tolist(), self.steps)
            if window is None:  # pinned: maybe a rate-limit conflict to report
                return None
            lo, hi, lo_x, hi_x = window
            if not self.all_free:
                lo_x, hi_x, fixed = self._lost_window(lo, hi, lo_x, hi_x)
            lo_bound, hi_bound = np.array(lo_x), np.array(hi_x)  # DAQP keeps them until the
        else:  # next call: new arrays
            lo, hi, lo_x, hi_x = self.lo, self.hi, self.lo_x, self.hi_x
            lo_bound, hi_bound = self.lo_bound, self.hi_bound
        backend = allocator.backend
        x, status, iterations = backend.solve_stacked(self.H, self.g, self.plan.no_rows, hi_bound,
                                                      lo_bound)
        if x is None or status != "optimal":
            return backend, x, status, iterations
        tol = FEASIBILITY_TOL
        if self.all_free:
            forces = []
            for value, low_x, high_x, low, high, s in zip(x.tolist(), lo_x, hi_x, lo, hi,
                                                          self.s_list, strict=True):
                # NaN fails the test; the general (relative) check and the general path judge
                # whatever fails it
                if not low_x - tol <= value <= high_x + tol:
                    return backend, x, status, iterations
                force = value * s
                if force < low:  # the guard of Allocator.allocate: round-off only
                    force = low
                elif force > high:
                    force = high
                forces.append(force)
        else:
            forces = self._with_lost(x.tolist(), lo, hi, lo_x, hi_x, fixed)
            if forces is None:
                return backend, x, status, iterations
        if not math.isfinite(sum(forces)):  # an infinite bound let an infinite value pass
            return backend, x, status, iterations
        command = np.array(forces)
        residual = _dot(G, command)  # as the controller computes it from a refilled problem
        residual += target  # G f - t
        allocator.stats["calls"] += 1
        return command, residual

    def _lost_window(self, lo: list[float], hi: list[float], lo_x: list[float],
                     hi_x: list[float]) -> tuple[list[float], list[float], list[float]]:
        """The free forces' scaled bounds and every force's fixed value, from the window.

        ``lo_x``, ``hi_x`` are every force's bounds over its force scale (the free ones' are
        their ``lo / scale_x``); a lost force is fixed at the admissible value of its window
        nearest to 0, as :meth:`AllocationProblem._refresh` fixes it.
        """
        free = self.free_list
        fixed = self.fixed.copy()
        zones = self.zones
        for i in self.lost:
            fixed[i] = _nearest_to_zero(lo[i], hi[i], zones[i])
        return [lo_x[i] for i in free], [hi_x[i] for i in free], fixed

    def _with_lost(self, values: list[float], lo: list[float], hi: list[float],
                   lo_x: list[float], hi_x: list[float], fixed: list[float]
                   ) -> list[float] | None:
        """The forces of the free ones' solution ``values`` with some force lost, or None.

        The bound test of :meth:`allocate`, then the forces assembled and clipped as
        :func:`~varact.allocation.hot_path._finish` does (the lost ones at their fixed values);
        None when a value fails the test or a force is not finite.
        """
        tol = FEASIBILITY_TOL
        for value, low_x, high_x in zip(values, lo_x, hi_x, strict=True):
            if not low_x - tol <= value <= high_x + tol:  # NaN fails too
                return None
        forces = fixed.copy()
        for i, value, s in zip(self.free_list, values, self.s_list, strict=True):
            forces[i] = value * s
        if not math.isfinite(sum(forces)):
            return None
        for i, (force, low, high) in enumerate(zip(forces, lo, hi, strict=True)):
            if force < low:  # the guard of Allocator.allocate: round-off only
                forces[i] = low
            elif force > high:
                forces[i] = high
        return forces


def _rate_window(previous: list[float], steps: tuple[tuple[float, float, float, float], ...]
                 ) -> tuple[list[float], list[float], list[float], list[float]] | None:
    """The effective bounds of the forces within their rate-limit window, or None if pinned.

    ``steps`` holds per force its rate-limit step, lower and upper bound (N) and force scale
    (N). Returns ``lo``, ``hi`` (``clip(previous -+ step, lower, upper)``, as
    :meth:`AllocationProblem._refresh <varact.allocation.AllocationProblem._refresh>` computes
    them) and ``lo / scale``, ``hi / scale``; None when some window is pinned (``lo == hi``:
    a rate-limit conflict the general path may have to report).
    """
    lo, hi, lo_x, hi_x = [], [], [], []
    for p, (step, low, high, scale) in zip(previous, steps, strict=True):
        a = p - step  # lower <= upper: clip(a, lower, upper) written out
        if a < low:
            a = low
        elif a > high:
            a = high
        b = p + step
        if b < low:
            b = low
        elif b > high:
            b = high
        if a == b:
            return None
        lo.append(a)
        hi.append(b)
        lo_x.append(a / scale)
        hi_x.append(b / scale)
    return lo, hi, lo_x, hi_x
