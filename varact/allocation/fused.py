"""``qp``'s weighted QP formed straight from the guidance selections: the controller's fused step.

Within one task structure and one efficiency vector ``d`` a controller's problem has
``G = S M^-1 A`` and ``t = y_d + S M^-1 n`` (``S`` the stacked task selections, ``y_d`` their
targets, ``n`` the bias), and ``qp``'s weighted QP (:func:`~varact.allocation.formulation.build_qp`)
is, with ``Gs = G diag(s)`` (``s`` the force scale) and the row factors ``rho``,

    H = (Gs^T diag(rho) Gs + mu diag(e)) / top,    h = -Gs^T diag(rho) t / top,

``top = h_ref (max rho + effort)``, ``mu = effort * h_1`` (:mod:`~varact.allocation.formulation`).
The general path also divides ``Gs`` and ``t`` by a power of two near ``max |Gs|``: every term
of ``H``, ``h``, ``h_ref`` and ``mu`` is quadratic in the rows, so that exact scaling cancels,
and :class:`FusedWeighted` leaves it out (it takes only task scales where it would not matter:
``h_ref`` between 1e-200 and 1e200). It forms the QP in few numpy calls:

- one product ``[S | y_d] X`` gives ``G``, ``Gs`` and ``-t`` (``X`` holds ``M^-1 A``,
  ``M^-1 A diag(s)`` and ``-M^-1 n``; only its last column changes per step);
- one product ``[Gs | -t]^T (rho * Gs)`` gives ``H`` (its first rows) and ``h`` (its last row);
- one product of the squared rows gives ``h_ref`` and the effort curvature ``h_1``.

The floating-point order differs from the general path (the forces agree to round-off, not to
the bit). Whatever is unusual goes back to the caller, which takes the general path: a
non-finite or huge target, a task scale out of range, a pinned rate-limit window, a solver
answer that is not optimal or lies outside its bounds (never clipped into place: the general
path judges that same answer, see :meth:`FusedWeighted.allocate`).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

from varact.allocation.formulation import EFFORT_FLOOR, priority_row_factors
from varact.allocation.problem import AllocationProblem
from varact.allocation.solution_check import FEASIBILITY_TOL

__all__ = ["FusedWeighted"]

Array = NDArray[np.float64]

#: task scales (``h_ref`` unnormalised) the fused step takes; others take the general path
_SCALE_RANGE = (1e-200, 1e200)
#: largest ``max |t| / sqrt(h_ref)`` the fused step takes (the general path refuses targets
#: above 1e100 times ``max |Gs|``)
_TARGET_RANGE = 1e50

_add, _dot, _multiply = np.add, np.dot, np.multiply
_subtract = np.subtract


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

    __slots__ = ("G", "Gaug", "Gs", "GstT", "Gw", "H", "K", "SQ", "V", "XT", "X_bias",
                 "allocator", "diag", "e_x", "effort_diag", "factors_sq", "g", "hi", "hi_bound",
                 "hi_x", "lo", "lo_bound", "lo_x", "m", "n", "neg_M_inv", "neg_t", "no_rows",
                 "rho", "s", "s_list", "scale", "steps", "tG", "uniform")

    def __init__(self, allocator: Any, problem: AllocationProblem, M_inv: Array,
                 M_inv_A: Array) -> None:
        n = problem.n
        m, r = problem.G.shape[0], M_inv.shape[0]
        self.allocator = allocator
        self.n, self.m = n, m
        s = problem.scale_x
        self.s = s
        self.s_list = s.tolist()
        # X (r x (2n+1)) = [M^-1 A diag(s), -M^-1 n, M^-1 A], kept transposed (its bias row
        # is written per step)
        XT = np.zeros((2 * n + 1, r))
        XT[:n] = (M_inv_A * s).T
        XT[n + 1:] = M_inv_A.T
        self.XT = XT.T
        self.X_bias = XT[n]
        self.neg_M_inv = -M_inv
        # S X - [0, y_d, 0] = [Gs | -t | G]
        self.Gaug = Gaug = np.empty((m, 2 * n + 1))
        self.Gs, self.neg_t, self.G = Gaug[:, :n], Gaug[:, n], Gaug[:, n + 1:]
        self.GstT = Gaug[:, :n + 1].T  # [Gs | -t]^T
        self.tG = Gaug[:, n:]  # [-t | G]: the residual is [-t | G] [1, f]
        rho = priority_row_factors(problem, allocator.gamma)
        # the factor of each entry's row in the shape of Gs (same-shape products are faster)
        self.rho = np.ascontiguousarray(np.broadcast_to(rho[:, None], (m, n)))
        top = problem.level_rows[0]
        factors = np.zeros((2, m))
        factors[0] = problem.row_weights
        factors[1, top] = rho[top]
        self.factors_sq = factors
        self.scale = float(rho.max()) + allocator.effort
        self.Gw = np.empty((m, n))
        self.SQ = np.empty((m, n))
        self.V = np.empty((2, n))
        self.K = np.empty((n + 1, n))  # rows 0..n-1: H, row n: h
        self.H, self.g = self.K[:n], self.K[n]
        self.diag = self.H.reshape(-1)[:: n + 1]
        self.e_x = problem.e_x.copy()
        self.uniform = all(w == 1.0 for w in self.e_x.tolist())
        self.effort_diag = np.empty(n)
        self.no_rows = np.zeros((0, n))
        limits = problem._limits
        s_list = self.s_list
        #: per force: rate-limit step (N), lower and upper bound (N), force scale (N)
        self.steps = None if limits.step is None else tuple(zip(
            limits.step.tolist(), limits.lower.tolist(), limits.upper.tolist(), s_list,
            strict=True))
        self.lo, self.hi = problem.lo.tolist(), problem.hi.tolist()
        self.lo_x, self.hi_x = problem.lo_x.tolist(), problem.hi_x.tolist()
        self.lo_bound, self.hi_bound = problem.lo_x.copy(), problem.hi_x.copy()

    @classmethod
    def for_problem(cls, allocator: Any, problem: AllocationProblem, M_inv: Array,
                    M_inv_A: Array) -> FusedWeighted | None:
        """The fused step for ``problem``'s structure, or None when it does not apply.

        It applies to ``qp`` weighted on its hot path (its own class, an exact backend with
        DAQP's stacked call) and a problem with efficiencies and no lost force, dead zone,
        L1 effort or preferred force.
        """
        from varact.allocation.qp import PrioritisedQP

        if type(allocator).allocate is not PrioritisedQP.allocate or not allocator._hot:
            return None
        if not allocator._hot_path_applies(problem):
            return None
        if problem.efficiency is None or problem.free.size != problem.n \
                or problem.has_preferred or problem.G.shape[0] == 0:
            return None
        if getattr(allocator.backend, "solve_stacked", None) is None:
            return None
        return cls(allocator, problem, M_inv, M_inv_A)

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
        _dot(self.neg_M_inv, bias, self.X_bias)
        _dot(S, self.XT, self.Gaug)
        _subtract(self.neg_t, y, out=self.neg_t)
        neg_t = self.neg_t.tolist()
        if not math.isfinite(sum(neg_t)):
            return None
        Gs, Gw = self.Gs, self.Gw
        _multiply(Gs, Gs, out=self.SQ)
        V = _dot(self.factors_sq, self.SQ, self.V).tolist()
        n = self.n
        h_ref = sum(V[0]) / n
        if not _SCALE_RANGE[0] < h_ref < _SCALE_RANGE[1]:
            return None
        limit = _TARGET_RANGE * math.sqrt(h_ref)
        if not (-limit <= min(neg_t) and max(neg_t) <= limit):
            return None
        curvature = V[1]
        largest = max(curvature)
        scale = max(min(curvature), EFFORT_FLOOR * largest) if largest > 0 else h_ref
        allocator = self.allocator
        mu = allocator.effort * scale
        _multiply(Gs, self.rho, out=Gw)
        K = self.K
        _dot(self.GstT, Gw, K)
        inv = 1.0 / (h_ref * self.scale)
        _multiply(K, inv, out=K)
        diag = self.diag
        if self.uniform:
            _add(diag, mu * inv, out=diag)
        else:
            _multiply(self.e_x, mu * inv, out=self.effort_diag)
            _add(diag, self.effort_diag, out=diag)
        if self.steps is not None:  # the rate-limit window within the bounds, in Python floats
            lo, hi, lo_x, hi_x = [], [], [], []
            for p, (step, low, high, s) in zip(previous.tolist(), self.steps,
                                              strict=True):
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
                if a == b:  # pinned: maybe a rate-limit conflict to report
                    return None
                lo.append(a)
                hi.append(b)
                lo_x.append(a / s)
                hi_x.append(b / s)
            lo_bound, hi_bound = np.array(lo_x), np.array(hi_x)  # DAQP keeps them until the
        else:  # next call: new arrays
            lo, hi, lo_x, hi_x = self.lo, self.hi, self.lo_x, self.hi_x
            lo_bound, hi_bound = self.lo_bound, self.hi_bound
        backend = allocator.backend
        x, status, iterations = backend.solve_stacked(self.H, self.g, self.no_rows, hi_bound,
                                                      lo_bound)
        if x is None or status != "optimal":
            return backend, x, status, iterations
        tol = FEASIBILITY_TOL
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
        if not math.isfinite(sum(forces)):  # an infinite bound let an infinite value pass
            return backend, x, status, iterations
        one_forces = np.array([1.0, *forces])
        residual = _dot(self.tG, one_forces)  # G f - t
        command = one_forces[1:]
        allocator.stats["calls"] += 1
        return command, residual
