"""One allocation problem per task structure, refilled in place at every control step.

Between law switches and efficiency changes a control loop solves problems of a fixed
structure: the same tasks (names, rows, priorities, weights), the same efficiencies (so the same
``A``, effort weights and lost thrusters), the same limits; only the task rows (law C's rows turn
with the sideslip), the targets, the bias and the previous command change. A
:class:`ProblemWorkspace` builds the first problem of a structure with the validating
:class:`~varact.allocation.ProblemBuilder`, and afterwards writes the new rows into that
problem's own arrays with the same arithmetic the builder uses (``G = S M^-1 A`` and
``t = y_d + S M^-1 n`` per task), then lets the problem recompute what depends on them. No
Task or AllocationProblem object is built on that path, and the problem's derived arrays are
rewritten in buffers it keeps (:meth:`AllocationProblem._refresh`).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

from varact.allocation import AllocationProblem, ProblemBuilder
from varact.allocation.fused import FusedWeighted
from varact.allocation.fused_pinv import FusedPinvZeta
from varact.errors import GuidanceError

__all__ = ["ProblemWorkspace", "structure_of"]

Array = NDArray[np.float64]

#: ``np.dot`` without its ``__array_function__`` dispatch (the same C function, the same BLAS)
_dot = getattr(np.dot, "_implementation", np.dot)


def structure_of(tasks: tuple[Any, ...]) -> tuple[Any, ...]:
    """What must stay the same for a problem to be refilled: names, rows, priorities, weights.

    A per-row weight (an array) enters as the tuple of its values, so two structures compare
    with ``==`` whatever their weights are.
    """
    return tuple([(task.name, len(task.S), task.priority, _weight_key(task.weight))
                  for task in tasks])


def _weight_key(weight: Any) -> Any:
    """A task's weight as a value ``==`` can compare: a number, or a tuple of numbers."""
    if type(weight) is float or type(weight) is int:
        return weight
    return tuple(np.ravel(np.asarray(weight, dtype=float)).tolist())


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

    __slots__ = ("_Minv", "_MinvA", "_S", "_law_S", "_law_tasks", "_law_weights", "_rows",
                 "_targets", "_term",
                 "_sorted", "fused",
                 "guidance_rows", "key", "names", "order", "priorities", "problem", "structure")

    def __init__(self, builder: ProblemBuilder, tasks: tuple[Any, ...], bias: Array, A: Array,
                 previous: Array | None, efficiency: Array, allocator: Any = None) -> None:
        self.problem: AllocationProblem = builder.build(tasks, bias, A, previous, efficiency)
        self.structure = structure_of(tasks)
        self.key = efficiency.tobytes()
        self._Minv = builder.M_inv
        self._MinvA = builder.M_inv @ A  # as ProblemBuilder.build computes it
        # where each task's rows sit in the stacked (priority-ordered) arrays
        order = sorted(range(len(tasks)), key=lambda i: tasks[i].priority)
        starts = [0] * len(tasks)
        row = 0
        for i in order:
            starts[i] = row
            row += tasks[i].S.shape[0]
        self._rows = tuple(slice(start, start + task.S.shape[0])
                           for start, task in zip(starts, tasks, strict=True))
        #: the guidance order is the priority order (the usual case: one concatenation)
        self._sorted = order == sorted(order)
        #: stacked row of each guidance-order row (None: the same order)
        index = np.concatenate([np.arange(r.start, r.stop) for r in self._rows])
        self.order = None if (index == np.arange(index.size)).all() else index
        self.names = tuple(task.name for task in tasks)
        self.priorities = tuple(int(task.priority) for task in tasks)
        #: rows of each task in guidance order
        self.guidance_rows = _consecutive_rows(tasks)
        # the guidance selections and targets, stacked by priority (ProblemBuilder's stack)
        self._S = np.empty((row, builder.r))
        self._targets = np.empty(row)
        self._term = np.empty(row)
        #: ``allocator``'s fused step for this structure (:mod:`varact.allocation.fused` for
        #: ``qp``, :mod:`varact.allocation.fused_pinv` for ``pinv-zeta``), or None
        self.fused = None
        self._law_tasks = self._law_S = self._law_weights = None
        if allocator is not None and self._sorted:
            self.fused = FusedWeighted.for_problem(allocator, self.problem, self._Minv,
                                                   self._MinvA) \
                or FusedPinvZeta.for_problem(allocator, self.problem, self._Minv, self._MinvA)
            if self.fused is not None:
                self._law_S = _stacked_base(tasks, "S", self._S.shape)
                if self._law_S is not None and _stacked_base(tasks, "target", (row,)) is not None:
                    self._law_tasks = tasks
                    weights = [task.weight for task in tasks]
                    if all(type(w) is float for w in weights):
                        self._law_weights = weights

    def fits(self, tasks: tuple[Any, ...]) -> bool:
        """True when ``tasks`` have this workspace's :attr:`structure`.

        A law that refills its own task objects in place (law C) hands the same tuple every
        step: only the weights of those tasks can then differ (their names, rows and
        priorities are fixed), so only they are compared.
        """
        if tasks is self._law_tasks and self._law_weights is not None \
                and [task.weight for task in tasks] == self._law_weights:
            return True
        return self.structure == structure_of(tasks)

    def allocate(self, tasks: tuple[Any, ...], bias: Array, previous: Array | None
                 ) -> tuple[Any, ...] | None:
        """The fused step (``qp``'s or ``pinv-zeta``'s) on this step's tasks, or None.

        See :meth:`FusedWeighted.allocate` and :meth:`FusedPinvZeta.allocate`. None when the
        workspace has no fused step (the caller refills and allocates).
        """
        fused = self.fused
        if fused is None:
            return None
        if tasks is self._law_tasks and tasks[0].S.base is self._law_S:  # law C's own arrays
            y = tasks[0].target.base
            if y is not None and y.shape == self._targets.shape \
                    and tasks[-1].target.base is y:
                return fused.allocate(self._law_S, y, bias, previous)
        S, targets = self._S, self._targets
        np.concatenate([task.S for task in tasks], out=S)
        np.concatenate([task.target for task in tasks], out=targets)
        return fused.allocate(S, targets, bias, previous)

    def rebase(self, builder: ProblemBuilder, A: Array, efficiency: Array) -> bool:
        """Take a new efficiency vector with the same thrusters lost; False if they differ.

        A thruster weakening changes ``d`` at every step. The problem's task structure and
        limits stay; what depends on ``d`` is replaced as :meth:`ProblemBuilder.build` would
        compute it (``M^-1 A``, the effort arrays), and the next :meth:`refill` or
        :meth:`allocate` writes the rows for the new ``A``. The fused step takes the new
        ``d`` too (or is dropped when it no longer applies: an L1 effort that ``d < 1`` turns
        on). ``A`` and ``efficiency`` are checked by the caller; they are kept, not copied.
        """
        weight, linear = builder._effort(efficiency)
        if not self.problem._rebase(weight, linear, efficiency, A):
            return False
        self._MinvA = builder.M_inv @ A  # as ProblemBuilder.build computes it
        self.key = efficiency.tobytes()
        fused = self.fused
        if fused is not None and not fused.rebase(self.problem, self._MinvA):
            self.fused = None
        return True

    def refill(self, tasks: tuple[Any, ...], bias: Array, previous: Array | None
               ) -> AllocationProblem:
        """The problem for this step's ``tasks`` (same structure), bias and previous command.

        The arithmetic of :func:`~varact.allocation.builder.stacked_rows`, into the problem's
        own arrays (the tasks' arrays are views of them): ``G = S M^-1 A``,
        ``t = y_d + S M^-1 n`` for the stacked ``S``.
        """
        problem = self.problem
        S, targets = self._S, self._targets
        if self._sorted:
            np.concatenate([task.S for task in tasks], out=S)
            np.concatenate([task.target for task in tasks], out=targets)
        else:
            for task, rows in zip(tasks, self._rows, strict=True):
                S[rows] = task.S
                targets[rows] = task.target
        _dot(S, self._MinvA, problem.G)
        _dot(S, _dot(self._Minv, bias), self._term)
        np.add(targets, self._term, out=problem.target)
        total = sum(problem.target.tolist())
        if not math.isfinite(total):
            raise GuidanceError(f"non-finite allocation target {problem.target}")
        problem._refresh(previous)
        return problem

    @property
    def rows(self) -> tuple[slice, ...]:
        """Rows of each task (guidance order) in the problem's stacked arrays."""
        return self._rows


def _stacked_base(tasks: tuple[Any, ...], name: str, shape: tuple[int, ...]) -> Array | None:
    """The array of ``shape`` whose consecutive rows are the tasks' ``name`` arrays, or None.

    A law that refills its tasks in place (law C) keeps their S rows as views of one array, and
    their targets as views of one array per step: the fused step then takes those arrays
    themselves (no concatenation).
    """
    first = getattr(tasks[0], name)
    base = first.base
    if type(base) is not np.ndarray or base.shape != shape or not base.flags.c_contiguous \
            or base.dtype != np.float64:
        return None
    start = base.__array_interface__["data"][0]
    offset = 0
    for task in tasks:
        part = getattr(task, name)
        if part.base is not base or part.__array_interface__["data"][0] != start + offset \
                or part.strides[-1] != base.strides[-1]:
            return None
        offset += part.nbytes
    return base if offset == base.nbytes else None


def _consecutive_rows(tasks: tuple[Any, ...]) -> tuple[slice, ...]:
    rows = []
    start = 0
    for task in tasks:
        size = task.S.shape[0]
        rows.append(slice(start, start + size))
        start += size
    return tuple(rows)
