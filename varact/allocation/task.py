"""One allocation task: rows ``G f`` that should equal a target.

A task says "these ``k`` linear combinations of the thruster forces should take these values",
with a priority level (1 = most important) and a weight per row. Tasks do not know what the rows
mean physically; a guidance task on body accelerations becomes an allocation task through
:func:`varact.allocation.problem_from_tasks`.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from varact._validation import as_finite_array
from varact.errors import ValidationError

__all__ = ["Task"]


@dataclass(frozen=True, eq=False)
class Task:
    """Rows ``G f`` of the force vector ``f`` that should equal ``target``.

    Parameters
    ----------
    name
        A label used in results and messages (e.g. ``"speed"``, ``"course"``).
    G
        Task matrix, shape ``(k, n)``: row ``j`` maps the ``n`` forces (N) to task value ``j``
        (in the task's own unit, e.g. m/s^2 per N).
    target
        Wanted value of ``G f``, shape ``(k,)``, same unit as the rows of ``G``.
    priority
        Priority level, an integer >= 0; the smallest is the most important (0: a guidance
        law's constraint rows, 1: the path tasks, 2: optional tasks).
    weight
        Weight of the rows inside their level: a positive scalar or one positive value per row.
        Dimensionless; it multiplies the squared residual of the row.

    Attributes
    ----------
    weights : ndarray, shape (k,)
        ``weight`` broadcast to one value per row.
    """

    name: str
    G: NDArray[np.float64]
    target: NDArray[np.float64]
    priority: int = 1
    weight: float | NDArray[np.float64] = 1.0
    weights: NDArray[np.float64] = field(init=False, repr=False)

    def __init__(
        self,
        name: str,
        G: ArrayLike,
        target: ArrayLike,
        priority: int = 1,
        weight: float | ArrayLike = 1.0,
    ) -> None:
        name = str(name)
        matrix = np.array(as_finite_array(f"task {name!r}: G", G), dtype=float)
        if matrix.ndim == 1:
            matrix = matrix.reshape(1, -1)
        if matrix.ndim != 2:
            raise ValidationError(
                f"task {name!r}: G", "a 2-D array of shape (k, n)", f"shape {matrix.shape}"
            )
        k = matrix.shape[0]
        goal = np.array(as_finite_array(f"task {name!r}: target", target), dtype=float).reshape(-1)
        if goal.shape != (k,):
            raise ValidationError(
                f"task {name!r}: target",
                f"an array of shape ({k},) (one value per row of G)",
                f"shape {np.shape(target)}",
            )
        if isinstance(priority, bool) or not isinstance(priority, (int, np.integer)):
            raise ValidationError(f"task {name!r}: priority", "an integer >= 0", priority)
        if priority < 0:
            raise ValidationError(
                f"task {name!r}: priority", "an integer >= 0 (0 = most important)", priority
            )
        weights = np.array(as_finite_array(f"task {name!r}: weight", weight), dtype=float)
        if weights.ndim == 0:
            weights = np.full(k, float(weights))
        weights = weights.reshape(-1)
        if weights.shape != (k,):
            raise ValidationError(
                f"task {name!r}: weight",
                f"a scalar or an array of shape ({k},)",
                f"shape {np.shape(weight)}",
            )
        if (weights <= 0).any():
            raise ValidationError(f"task {name!r}: weight", "positive values", weights)
        matrix.setflags(write=False)
        goal.setflags(write=False)
        weights.setflags(write=False)
        object.__setattr__(self, "name", name)
        object.__setattr__(self, "G", matrix)
        object.__setattr__(self, "target", goal)
        object.__setattr__(self, "priority", int(priority))
        object.__setattr__(self, "weight", weight)
        object.__setattr__(self, "weights", weights)

    @classmethod
    def from_checked(cls, name: str, G: NDArray[np.float64], target: NDArray[np.float64],
                     priority: int, weights: NDArray[np.float64]) -> Task:
        """Build a task from parts already checked (no validation; used by builders).

        ``G`` is a finite float (k, n) array, ``target`` a finite (k,) array, ``priority`` an
        int >= 1 and ``weights`` a positive (k,) array; they are stored as given.
        """
        task = object.__new__(cls)
        object.__setattr__(task, "name", name)
        object.__setattr__(task, "G", G)
        object.__setattr__(task, "target", target)
        object.__setattr__(task, "priority", priority)
        object.__setattr__(task, "weight", weights)
        object.__setattr__(task, "weights", weights)
        return task

    @property
    def n_rows(self) -> int:
        """Number of rows ``k``."""
        return int(self.G.shape[0])

    @property
    def n_forces(self) -> int:
        """Number of forces ``n`` (columns of ``G``)."""
        return int(self.G.shape[1])

    def residual(self, forces: ArrayLike) -> NDArray[np.float64]:
        """Return ``G f - target`` for the forces ``f`` (N)."""
        return self.G @ np.asarray(forces, dtype=float) - self.target
