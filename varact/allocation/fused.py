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
#: largest ``max |t|^2 / h_ref`` the fused step takes (the general path refuses above ~1e200)
_TARGET_RANGE2 = 1e100

_add, _dot, _maximum, _minimum, _multiply = np.add, np.dot, np.maximum, np.minimum, np.multiply
_divide, _concatenate = np.divide, np.concatenate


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

    __slots__ = ("G", "Gaug", "Gs", "Gst", "Gw", "H", "K", "S", "SQ", "Saug", "V", "XT", "X_bias",
                 "allocator", "diag", "e_x", "effort_diag", "factors_sq", "g", "hi", "hi_x", "lo",
                 "lo_x", "lower", "m", "n", "neg_M_inv", "neg_t", "no_rows", "rho_col", "s",
                 "s_list", "scale", "steps", "uniform", "upper", "y")

    def __init__(self, allocator: Any, problem: AllocationProblem, M_inv: Array,
                 M_inv_A: Array) -> None:
        n = problem.n
        m, r = problem.G.shape[0], M_inv.shape[0]
        self.allocator = allocator
        self.n, self.m = n, m
        s = problem.scale_x
        self.s = s
        self.s_list = s.tolist()
        # X (r+1) x (2n+1) = [[M^-1 A, M^-1 A diag(s), -M^-1 n], [0, 0, -1]], kept transposed
        XT = np.zeros((2 * n + 1, r + 1))
        XT[:n, :r] = M_inv_A.T
        XT[n:2 * n, :r] = (M_inv_A * s).T
        XT[2 * n, r] = -1.0
        self.XT = XT
        self.X_bias = XT[2 * n, :r]
        self.neg_M_inv = -M_inv
        # [S | y_d] and the product [G | Gs | -t]
        self.Saug = Saug = np.empty((m, r + 1))
        self.S, self.y = Saug[:, :r], Saug[:, r]
        self.Gaug = Gaug = np.empty((m, 2 * n + 1))
        self.G, self.Gs, self.Gst, self.neg_t = (Gaug[:, :n], Gaug[:, n:2 * n], Gaug[:, n:],
                                                 Gaug[:, 2 * n])
        rho = priority_row_factors(problem, allocator.gamma)
        self.rho_col = np.ascontiguousarray(rho[:, None])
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
        self.lower, self.upper = limits.lower.tolist(), limits.upper.tolist()
        #: the rate-limit step per force (N), or None without rate limits
        self.steps = None if limits.step is None else limits.step.tolist()
        self.lo, self.hi = problem.lo.tolist(), problem.hi.tolist()
        self.lo_x, self.hi_x = problem.lo_x.copy(), problem.hi_x.copy()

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

    def allocate(self, S_parts: list[Array], y_parts: list[Array], bias: Array,
                 previous: Array | None) -> tuple[Array, Array] | tuple[Any, ...] | None:
        """The forces for this step, or what the general path needs to decide.

        Parameters
        ----------
        S_parts, y_parts
            The tasks' selections (rows x r) and targets, in priority order.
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
        _concatenate(S_parts, out=self.S)
        _concatenate(y_parts, out=self.y)
        _dot(self.neg_M_inv, bias, self.X_bias)
        _dot(self.Saug, self.XT.T, self.Gaug)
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
        if max(map(abs, neg_t)) ** 2 > _TARGET_RANGE2 * h_ref:
            return None
        curvature = V[1]
        largest = max(curvature)
        scale = max(min(curvature), EFFORT_FLOOR * largest) if largest > 0 else h_ref
        allocator = self.allocator
        mu = allocator.effort * scale
        _multiply(Gs, self.rho_col, out=Gw)
        K = self.K
        _dot(self.Gst.T, Gw, K)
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
            for p, step, low, high, s in zip(previous.tolist(), self.steps, self.lower,
                                             self.upper, self.s_list, strict=True):
                a = p - step
                a = low if a < low else a
                a = high if a > high else a
                b = p + step
                b = low if b < low else b
                b = high if b > high else b
                if a == b:  # pinned: maybe a rate-limit conflict to report
                    return None
                lo.append(a)
                hi.append(b)
                lo_x.append(a / s)
                hi_x.append(b / s)
            bounds_x = np.array((lo_x, hi_x))
            self.lo_x, self.hi_x = bounds_x  # the model keeps them until the next call
        else:
            lo, hi = self.lo, self.hi
        backend = allocator.backend
        x, status, iterations = backend.solve_stacked(self.H, self.g, self.no_rows, self.hi_x,
                                                      self.lo_x)
        if x is None or status != "optimal":
            return backend, x, status, iterations
        tol = FEASIBILITY_TOL
        forces = []
        total = 0.0
        for value, low_f, high_f, s in zip(x.tolist(), lo, hi, self.s_list, strict=True):
            if not low_f / s - tol <= value <= high_f / s + tol:
                # the general check (relative) decides; the general path judges this answer
                return backend, x, status, iterations
            force = value * s
            total += force
            forces.append(min(max(force, low_f), high_f))
        if total - total != 0.0:
            return backend, x, status, iterations
        command = np.array(forces)
        residual = _dot(self.G, command)
        _add(residual, self.neg_t, out=residual)
        allocator.stats["calls"] += 1
        return command, residual
