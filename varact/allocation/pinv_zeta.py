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

import math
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


#: a 3-column matrix of 1 to 3 rows is solved in closed form when its rows are this far from
#: dependent (the ratio below); the error is then a few 1e-16 / ratio relative, else the SVD
_CLOSED_FORM_RATIO = 1e-3


def _cross(a: tuple[float, float, float], b: tuple[float, float, float]
           ) -> tuple[float, float, float]:
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def _dot(a: tuple[float, float, float], b: tuple[float, float, float]) -> float:
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def _closed_form(rows: list, rhs: list) -> list[float] | None:
    """``pinv(G) t`` for a 3-column ``G`` of full row rank, by cross products, or ``None``.

    One row ``r``: ``t r / |r|^2``. Two rows, with ``c = r0 x r1`` normal to their plane:
    ``(t0 (r1 x c) + t1 (c x r0)) / |c|^2``, which satisfies both rows and is orthogonal to
    ``c`` (in the row space: the minimum-norm solution). Three rows: ``G^-1 t = (t0 (r1 x r2)
    + t1 (r2 x r0) + t2 (r0 x r1)) / det``. ``None`` when the rows are nearly dependent
    (``|c|`` or ``|det|`` below :data:`_CLOSED_FORM_RATIO` times the product of the row
    lengths): the SVD, with NumPy's cutoff, handles those.
    """
    if len(rows) == 1:
        r = rows[0]
        norm2 = _dot(r, r)
        if not norm2 > 0.0:
            return None
        scale = rhs[0] / norm2
        return [scale * r[0], scale * r[1], scale * r[2]]
    if len(rows) == 2:
        r0, r1 = rows
        c = _cross(r0, r1)
        c2 = _dot(c, c)
        if not c2 > (_CLOSED_FORM_RATIO ** 2) * _dot(r0, r0) * _dot(r1, r1):
            return None
        a, b = _cross(r1, c), _cross(c, r0)
        t0, t1 = rhs[0] / c2, rhs[1] / c2
        return [t0 * a[0] + t1 * b[0], t0 * a[1] + t1 * b[1], t0 * a[2] + t1 * b[2]]
    r0, r1, r2 = rows
    a, b, c = _cross(r1, r2), _cross(r2, r0), _cross(r0, r1)
    det = _dot(r0, a)
    lengths = math.sqrt(_dot(r0, r0) * _dot(r1, r1) * _dot(r2, r2))
    if not abs(det) > _CLOSED_FORM_RATIO * lengths:
        return None
    t0, t1, t2 = rhs[0] / det, rhs[1] / det, rhs[2] / det
    return [t0 * a[0] + t1 * b[0] + t2 * c[0], t0 * a[1] + t1 * b[1] + t2 * c[1],
            t0 * a[2] + t1 * b[2] + t2 * c[2]]


def _pinv_solve(matrix: np.ndarray, rhs: np.ndarray) -> np.ndarray:
    """``pinv(matrix) @ rhs`` (the cutoff of :func:`numpy.linalg.pinv`).

    Three columns and up to three well-separated rows: in closed form (:func:`_closed_form`);
    otherwise from one thin SVD.
    """
    if matrix.shape[1] == 3 and matrix.shape[0] <= 3:
        solution = _closed_form(matrix.tolist(), rhs.tolist())
        if solution is not None:
            return np.array(solution)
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
