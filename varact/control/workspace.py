"""One allocation problem per task structure, refilled in place at every control step.

Between law switches and efficiency changes a control loop solves problems of a fixed
structure: the same tasks (names, rows, priorities, weights), the same efficiencies (so the same
``A``, effort weights and lost thrusters), the same limits; only the task rows (law C's rows turn
with the sideslip), the targets, the bias and the previous command change. A
:class:`ProblemWorkspace` builds the first problem of a structure with the validating
:class:`~varact.allocation.ProblemBuilder`, and afterwards writes the new rows into that
problem's own arrays with the same arithmetic the builder uses (``G = S M^-1 A`` and
``t = y_d + S M^-1 n`` per task), then lets the problem recompute what depends on them. No
Task or AllocationProblem object is built on that path.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

from varact.allocation import AllocationProblem, ProblemBuilder
from varact.errors import GuidanceError

__all__ = ["ProblemWorkspace", "structure_of"]

Array = NDArray[np.float64]


def structure_of(tasks: tuple[Any, ...]) -> tuple[Any, ...]:
    """What must stay the same for a problem to be refilled: names, rows, priorities, weights."""
    return tuple((task.name, task.S.shape[0], task.priority, task.weight) for task in tasks)


class ProblemWorkspace:
    """The problem of one task structure and one efficiency vector, refilled step after step.

    Parameters
    ----------
    builder
        The controller's builder (validated limits, ``M^-1``, effort rule).
    tasks
        The guidance tasks of the first step of this structure.
    bias, A, previous, efficiency
        As for :meth:`ProblemBuilder.build`; ``A`` and ``efficiency`` are fixed for the
        workspace's life.
    """

    __slots__ = ("_Minv", "_MinvA", "_rows", "_stacked", "guidance_rows", "key", "names",
                 "order", "priorities", "problem", "structure")

    def __init__(self, builder: ProblemBuilder, tasks: tuple[Any, ...], bias: Array, A: Array,
                 previous: Array | None, efficiency: Array) -> None:
        self.problem: AllocationProblem = builder.build(tasks, bias, A, previous, efficiency)
        self.structure = structure_of(tasks)
        self.key = efficiency.tobytes()
        self._Minv = builder.M_inv
        self._MinvA = builder.M_inv @ A
        problem = self.problem
        # where each task's rows sit in the stacked (priority-ordered) arrays
        order = sorted(range(len(tasks)), key=lambda i: tasks[i].priority)
        starts = [0] * len(tasks)
        row = 0
        for i in order:
            starts[i] = row
            row += tasks[i].S.shape[0]
        self._rows = tuple(slice(start, start + task.S.shape[0])
                           for start, task in zip(starts, tasks, strict=True))
        #: stacked row of each guidance-order row (None: the same order)
        index = np.concatenate([np.arange(r.start, r.stop) for r in self._rows])
        self.order = None if (index == np.arange(index.size)).all() else index
        self.names = tuple(task.name for task in tasks)
        self.priorities = tuple(int(task.priority) for task in tasks)
        #: rows of each task in guidance order
        self.guidance_rows = _consecutive_rows(tasks)
        # the tasks' own arrays become views of the stacked rows: one write updates both
        views = []
        for alloc_task, rows in zip(problem.tasks, self._rows, strict=True):
            object.__setattr__(alloc_task, "G", problem.G[rows])
            object.__setattr__(alloc_task, "target", problem.target[rows])
            views.append((alloc_task.G, alloc_task.target))
        self._stacked = tuple(views)

    def refill(self, tasks: tuple[Any, ...], bias: Array, previous: Array | None
               ) -> AllocationProblem:
        """The problem for this step's ``tasks`` (same structure), bias and previous command."""
        problem = self.problem
        MinvA = self._MinvA
        Minv_n = self._Minv @ bias
        for task, (G, target) in zip(tasks, self._stacked, strict=True):
            S = task.S
            np.matmul(S, MinvA, out=G)
            np.add(task.target, S @ Minv_n, out=target)
        total = float(problem.target.sum())
        if not math.isfinite(total):
            raise GuidanceError(f"non-finite allocation target {problem.target}")
        problem._refresh(previous)
        return problem

    @property
    def rows(self) -> tuple[slice, ...]:
        """Rows of each task (guidance order) in the problem's stacked arrays."""
        return self._rows


def _consecutive_rows(tasks: tuple[Any, ...]) -> tuple[slice, ...]:
    rows = []
    start = 0
    for task in tasks:
        size = task.S.shape[0]
        rows.append(slice(start, start + size))
        start += size
    return tuple(rows)
