"""``pinv-zeta``: the source report's reference allocator (eqs. 16-20, 27, 30-32).

The report inverts the affine map from forces to the task values with a Moore-Penrose inverse
of the rows selected by a rank test on the actuation matrix ``A``::

    F = (zeta(A) B A)^+ zeta(A) (targets - b)                       (eq. 20 / 32)

with ``zeta(A)`` = all rows if rank(A) >= 3, the first two rows (the path tasks) if rank 2,
and no row (F = 0) if rank <= 1 (eq. 16). In the generic problem language the task rows are
stacked by priority and ``zeta`` keeps whole priority levels, most important first, while their
total row count does not exceed the rank: with the report's stack (two path rows at priority 1,
the orientation row at priority 2) that is exactly eq. 16.

Rank test (documented tolerance)
--------------------------------
rank(A) = number of singular values ``> rank_tol * sigma_max(A)`` (relative tolerance,
default ``1e-9``); rank 0 when ``A`` is zero. ``A`` is the problem's ``actuation`` matrix when
given (``problem_from_tasks`` passes the plant's ``A = A' diag(d)``), else the stacked task matrix.

No limits, no dead zones, no weights: this is the exact, unconstrained reference. As an
efficiency ``d_i -> 0`` the inverse grows like ``1 / d_i`` until the rank switch, where it jumps.
"""

from __future__ import annotations

from time import perf_counter

import numpy as np
from scipy.linalg.lapack import dgesdd as _dgesdd

from varact._validation import as_finite_float
from varact.allocation.base import Allocator
from varact.allocation.problem import AllocationProblem
from varact.allocation.result import AllocationResult
from varact.errors import ValidationError

__all__ = ["PinvZeta", "numerical_rank", "zeta_rows"]


def numerical_rank(matrix: np.ndarray, rank_tol: float = 1e-9) -> int:
    """Number of singular values of ``matrix`` above ``rank_tol`` times the largest one."""
    if matrix.size == 0:
        return 0
    sv = np.linalg.svd(matrix, compute_uv=False)
    top = sv[0]
    if not top > 0:
        return 0
    return int((sv > rank_tol * top).sum())


_EPS = float(np.finfo(float).eps)


def _thin_svd(matrix: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``numpy.linalg.svd(matrix, full_matrices=False)`` through LAPACK's ``dgesdd`` directly.

    The routine NumPy calls too, without the microseconds of NumPy's wrapper that dominate
    on a 3 x 3 matrix (SciPy's LAPACK build may round the last bits differently). Where LAPACK
    reports a failure, NumPy's call (which raises, as before).
    """
    u, sv, vt, info = _dgesdd(matrix, full_matrices=0)
    if info != 0:
        return np.linalg.svd(matrix, full_matrices=False)
    return u, sv, vt


def _pinv_solve(matrix: np.ndarray, rhs: np.ndarray) -> np.ndarray:
    """``pinv(matrix) @ rhs`` from one thin SVD (same cutoff as :func:`numpy.linalg.pinv`)."""
    u, sv, vt = _thin_svd(matrix)
    cutoff = max(matrix.shape) * _EPS * sv[0] if sv.size else 0.0
    if sv.size and sv[-1] > cutoff:  # (descending) every one kept: no selection to make
        return vt.T @ ((u.T @ rhs) / sv)
    keep = sv > cutoff
    return vt[keep].T @ ((u.T[keep] @ rhs) / sv[keep])


def zeta_rows(problem: AllocationProblem, rank: int) -> tuple[int, list[int]]:
    """Return ``(k, kept_levels)``: the first ``k`` stacked rows, whole levels, with k <= rank."""
    kept: list[int] = []
    count = 0
    for j, rows in enumerate(problem.level_rows):
        size = rows.stop - rows.start
        if count + size > rank:
            break
        count += size
        kept.append(problem.levels[j])
    return count, kept


class PinvZeta(Allocator):
    """The report's rank-switched Moore-Penrose inverse (no limits).

    Parameters
    ----------
    rank_tol
        Relative singular-value tolerance of the rank test (see the module docstring).
    """

    name = "pinv-zeta"
    respects_limits = False

    def __init__(self, *, rank_tol: float = 1e-9) -> None:
        super().__init__()
        tol = as_finite_float("rank_tol", rank_tol)
        if not 0 < tol < 1:
            raise ValidationError("rank_tol", "a relative tolerance in (0, 1)", rank_tol)
        self.rank_tol = tol
        self._rank_of: tuple[tuple, int] | None = None

    def reset(self) -> None:  # noqa: D102
        super().reset()
        self._rank_of = None

    def _rank(self, matrix: np.ndarray) -> int:
        """Numerical rank of ``matrix``, reused while it does not change (A between faults)."""
        key = (matrix.shape, matrix.tobytes())
        cached = self._rank_of
        if cached is None or cached[0] != key:
            cached = self._rank_of = (key, numerical_rank(matrix, self.rank_tol))
        return cached[1]

    def solve(self, problem: AllocationProblem) -> AllocationResult:  # noqa: D102
        start = perf_counter()
        matrix = problem.actuation if problem.actuation is not None else problem.G
        rank = self._rank(matrix)
        k, kept = zeta_rows(problem, rank)
        if k:
            forces = _pinv_solve(problem.G[:k], problem.target[:k])
        else:
            forces = np.zeros(problem.n)
        dropped = tuple(t.name for t in problem.tasks if t.priority not in kept)
        notes = (f"rank {rank}: kept priority levels {kept}",) if dropped else ()
        return AllocationResult(
            forces,
            problem,
            allocator=self.name,
            solve_time=perf_counter() - start,
            notes=notes,
            info={"rank": rank, "kept_levels": kept, "dropped_tasks": dropped},
        )
