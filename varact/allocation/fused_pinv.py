"""``pinv-zeta`` straight from the guidance selections: the controller's fused step.

Within one task structure and one efficiency vector ``d`` the rank of ``A`` is fixed, and so is
``zeta``: the first ``k`` stacked rows the report's inverse keeps (eq. 16). :class:`FusedPinvZeta`
goes from the stacked selections ``S``, targets ``y_d`` and bias ``n`` to the forces with the
floating-point operations of
:meth:`ProblemWorkspace.refill <varact.control.workspace.ProblemWorkspace.refill>`
(``G = S M^-1 A``, ``t = y_d + S M^-1 n``) followed by :meth:`PinvZeta.solve
<varact.allocation.pinv_zeta.PinvZeta.solve>` (``pinv(G[:k]) t[:k]``), so the forces are the
same to the last bit, without the problem's refresh (scaled rows, bounds and row norms, which
the unconstrained inverse does not use), the guard or a result object.

Whatever is unusual goes back to the caller, which takes the general path: a non-finite row or
target (the refill refuses it), rows or targets at scales the problem's checks might refuse
(all-zero rows, rows whose product with the force scale overflows, targets far above what the
rows produce), and forces that are not finite (the guard's fallback).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

from varact.allocation.pinv_zeta import PinvZeta, _pinv_solve, zeta_rows
from varact.allocation.problem import TARGET_RANGE, AllocationProblem

__all__ = ["FusedPinvZeta"]

Array = NDArray[np.float64]

#: largest ``max |G_ij| * max s_j`` the fused step takes (far below overflow)
_ROW_LIMIT = 1e300

#: half of TARGET_RANGE: ``max |G_ij s_j| >= top * min s`` and the problem's power of two
#: lies within a factor 2 above it, so targets below this times ``top * min s`` pass its check
_HALF_RANGE = 0.5 * TARGET_RANGE

_add = np.add
_dot = getattr(np.dot, "_implementation", np.dot)  # np.dot without its dispatch


class FusedPinvZeta:
    """``pinv-zeta`` for one task structure and one ``d``: from ``S``, ``y_d`` and the bias.

    Build it with :meth:`for_problem` (None when the fused step does not apply).

    Parameters
    ----------
    allocator
        The ``pinv-zeta`` allocator.
    problem
        The first problem of the structure (built by the general builder, with its actuation
        matrix ``A``).
    M_inv, M_inv_A
        ``M^-1`` (r x r) and ``M^-1 A`` (r x n), fixed for the object's life.
    """

    __slots__ = ("G", "Minv", "MinvA", "allocator", "k", "n", "s_max", "s_min", "target",
                 "term", "zeros")

    def __init__(self, allocator: PinvZeta, problem: AllocationProblem, M_inv: Array,
                 M_inv_A: Array) -> None:
        m, n = problem.G.shape
        self.allocator = allocator
        self.n = n
        self.Minv, self.MinvA = M_inv, M_inv_A
        # the rank of A and the rows zeta keeps, as PinvZeta.solve finds them (and caches)
        rank = allocator._rank(problem.actuation)
        self.k = zeta_rows(problem, rank)[0]
        scales = problem.scale_x.tolist()  # the free forces' scales (N)
        self.s_max, self.s_min = max(scales), min(scales)
        # the arrays of the refilled problem, in the layout the builder gives them
        self.G = np.empty((m, n))
        self.term = np.empty(m)
        self.target = np.empty(m)
        self.zeros = np.zeros(n)

    @classmethod
    def for_problem(cls, allocator: Any, problem: AllocationProblem, M_inv: Array,
                    M_inv_A: Array) -> FusedPinvZeta | None:
        """The fused step for ``problem``'s structure, or None when it does not apply.

        It applies to ``pinv-zeta`` itself (not a subclass, which may solve otherwise) on a
        problem with its actuation matrix (the rank test's matrix, fixed with ``d``), some
        free force and some task row.
        """
        if type(allocator) is not PinvZeta or type(problem) is not AllocationProblem:
            return None
        if problem.actuation is None or problem.efficiency is None \
                or problem.free.size == 0 or problem.G.shape[0] == 0:
            return None
        return cls(allocator, problem, M_inv, M_inv_A)

    def rebase(self, problem: AllocationProblem, M_inv_A: Array) -> bool:
        """Take the problem's new efficiencies (same lost set): ``M^-1 A``, rank and ``zeta``."""
        self.MinvA = M_inv_A
        self.k = zeta_rows(problem, self.allocator._rank(problem.actuation))[0]
        return True

    def allocate(self, S: Array, y: Array, bias: Array, previous: Array | None
                 ) -> tuple[Array, Array] | None:
        """The forces for this step, or None when the general path must take it.

        Parameters
        ----------
        S, y
            The tasks' selections (m x r) and targets (m,), stacked in priority order.
        bias
            The bias ``n`` (r,).
        previous
            The previous command (N); the unconstrained inverse does not use it.

        Returns
        -------
        ``(forces, residual)``: the forces (N) and ``G f - t`` in priority order; or None.
        """
        G, target = self.G, self.target
        # the refill's rows: G = S M^-1 A, t = y_d + S (M^-1 n)
        _dot(S, self.MinvA, G)
        _dot(S, _dot(self.Minv, bias), self.term)
        _add(y, self.term, target)
        targets = target.tolist()
        values = G.ravel().tolist()
        if not math.isfinite(sum(targets) + sum(values)):
            return None  # the refill refuses it (GuidanceError)
        top = max(map(abs, values))  # lost columns are 0: the largest free entry
        # the problem's checks pass: finite scaled rows, targets within TARGET_RANGE of them
        if not (0.0 < top and top * self.s_max < _ROW_LIMIT
                and max(map(abs, targets)) <= _HALF_RANGE * (top * self.s_min)):
            return None
        k = self.k
        forces = _pinv_solve(G[:k], target[:k]) if k else self.zeros.copy()
        if not math.isfinite(sum(forces.tolist())):
            return None  # the guard's fallback
        residual = _dot(G, forces)  # as the controller computes it from a refilled problem
        residual -= target  # G f - t
        self.allocator.stats["calls"] += 1
        return forces, residual
