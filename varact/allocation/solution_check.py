"""Checks of a QP solution before it is accepted: feasibility and the KKT conditions.

A backend's word is not taken for it: an active-set solver can return a point outside its box
on a badly scaled problem, and a first-order solver stopped by its iteration or time budget
returns a point that is feasible but far from optimal. Both checks work on the solver data of a
:class:`~varact.allocation.formulation.QPData` (variables scaled to O(1), constraint rows of
unit norm), so their tolerances are relative.

- :func:`violation`: largest violation of the bounds and of the general constraints;
- :func:`suboptimality_bound`: from the KKT conditions, a bound on how far the objective at a
  point exceeds the minimum (the stationarity residual with the multipliers of the nearly
  active constraints found by non-negative least squares, and their slacks); the allocators
  compare it with the objective's own value (:attr:`QPData.offset` completes it).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import nnls

__all__ = ["FEASIBILITY_TOL", "KKT_TOL", "suboptimality_bound", "violation"]

Array = NDArray[np.float64]

#: Largest bound or constraint violation accepted (scaled forces and normalised rows).
FEASIBILITY_TOL = 1e-7

#: Largest relative excess of the objective over its minimum accepted from an approximate
#: backend (as bounded by :func:`suboptimality_bound`).
KKT_TOL = 1e-6

#: A constraint within this distance of its bound counts as active in :func:`kkt_residual`.
ACTIVE_TOL = 1e-7


def violation(y: Array, lo: Array, hi: Array, C: Array, cl: Array, cu: Array) -> float:
    """Return the largest violation of ``lo <= y <= hi`` and ``cl <= C y <= cu`` (>= 0).

    Violations are relative to ``1 + |bound|``; NaN in ``y`` counts as infinite.
    """
    if not np.isfinite(y).all():
        return float("inf")
    worst = max(_below(y, lo), _below(-y, -hi))
    if C.shape[0]:
        v = C @ y
        worst = max(worst, _below(v, cl), _below(-v, -cu))
    return worst


def _below(value: Array, bound: Array) -> float:
    """Largest relative amount by which ``value`` lies below a finite ``bound`` (>= 0)."""
    finite = np.isfinite(bound)
    if not finite.any():
        return 0.0
    b = bound[finite]
    return float(np.max((b - value[finite]) / (1.0 + np.abs(b)), initial=0.0))


def _active(value: Array, bound: Array) -> NDArray[np.bool_]:
    """``value`` within :data:`ACTIVE_TOL` of a finite lower ``bound``."""
    with np.errstate(invalid="ignore"):
        near = value - bound <= ACTIVE_TOL * (1.0 + np.abs(bound))
    return near & np.isfinite(bound)


def suboptimality_bound(
    H: Array, h: Array, y: Array, lo: Array, hi: Array, C: Array, cl: Array, cu: Array
) -> float:
    """Return a bound on how much ``0.5 y'Hy + h'y`` at the feasible ``y`` exceeds the minimum.

    The gradient ``H y + h`` must be a non-negative combination of the outward normals of the
    constraints active at ``y`` (within :data:`ACTIVE_TOL`); the best such combination
    ``lambda`` is found by non-negative least squares, leaving the stationarity residual ``r``.
    For a strongly convex QP (smallest eigenvalue ``m`` of ``H``) the excess is at most
    ``|r|^2 / (2 m) + sum_i lambda_i s_i``, ``s_i`` the slack of the nearly active constraint
    ``i``. 0 at an exact optimum, whatever the solver; ``inf`` when ``H`` is not positive
    definite or ``y`` not finite.
    """
    if not np.isfinite(y).all():
        return float("inf")
    n = y.size
    grad = H @ y + h
    columns = []
    slacks = []
    eye = np.eye(n)
    for matrix, value, lower, upper in ((eye, y, lo, hi),
                                        (C, C @ y if C.shape[0] else np.zeros(0), cl, cu)):
        if not matrix.shape[0]:
            continue
        at_lo = _active(value, lower)
        at_hi = _active(-value, -upper)
        if at_lo.any():
            columns.append(matrix[at_lo].T)  # grad = +lambda a_i at a lower bound
            slacks.append(value[at_lo] - lower[at_lo])
        if at_hi.any():
            columns.append(-matrix[at_hi].T)
            slacks.append(upper[at_hi] - value[at_hi])
    smallest = float(np.linalg.eigvalsh(H)[0]) if n else 1.0
    if not smallest > 0:
        return float("inf")
    if not columns:
        return float(grad @ grad) / (2 * smallest)
    M = np.hstack(columns)
    weights, residual = nnls(M, grad, maxiter=50 * M.shape[1])
    slack = np.maximum(np.concatenate(slacks), 0.0)
    return float(residual) ** 2 / (2 * smallest) + float(weights @ slack)
