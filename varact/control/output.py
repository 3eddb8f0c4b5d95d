"""What one control step returns: the forces and everything a caller may want to log."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

__all__ = ["ControlOutput", "StepTimings", "TaskValues"]

Array = NDArray[np.float64]


_EMPTY = np.zeros(0)
_EMPTY.setflags(write=False)
_new = object.__new__


class TaskValues:
    """The guidance tasks of one step and what the commanded forces achieve on them.

    The rows of every task are stacked in the guidance order (``rows[i]`` is the slice of task
    ``names[i]``). Values are on the body accelerations: ``target`` is what guidance asked,
    ``achieved`` is ``S M^-1 (A f - n)`` for the commanded forces ``f`` with the efficiencies
    the controller believes, in the units of the rows (m/s^2, rad/s^2, or m/s^2 times a
    speed for the course row of law C).

    Attributes
    ----------
    names, priorities : tuple
        Task names and their priority levels (1 = highest).
    rows : tuple of slice
        Rows of each task in the stacked arrays.
    target, residuals : ndarray, shape (m,)
        Guidance targets and ``achieved - target``.
    """

    __slots__ = ("_achieved", "_norms", "_target", "_targets", "names", "priorities",
                 "residuals", "rows")

    def __init__(self, names: tuple[str, ...] = (), priorities: tuple[int, ...] = (),
                 rows: tuple[slice, ...] = (), target: Array = _EMPTY,
                 residuals: Array = _EMPTY) -> None:
        self.names = names
        self.priorities = priorities
        self.rows = rows
        self._target: Array | None = target
        self._targets: tuple[Array, ...] = ()
        self.residuals = residuals
        self._achieved: Array | None = None
        self._norms: Array | None = None

    @classmethod
    def _of_targets(cls, names: tuple[str, ...], priorities: tuple[int, ...],
                    rows: tuple[slice, ...], targets: tuple[Array, ...],
                    residuals: Array) -> TaskValues:
        """Values whose ``target`` is stacked from the tasks' ``targets`` arrays when read.

        The control step's path: most steps nobody reads the targets. The arrays must not be
        written afterwards (the laws make new target arrays every step).
        """
        values = _new(cls)
        values.names = names
        values.priorities = priorities
        values.rows = rows
        values._target = None
        values._targets = targets
        values.residuals = residuals
        values._achieved = None
        values._norms = None
        return values

    @property
    def target(self) -> Array:
        """Guidance targets (m,), the tasks' rows stacked in the guidance order."""
        if self._target is None:
            self._target = np.concatenate(self._targets)
            self._targets = ()
        return self._target

    def __len__(self) -> int:
        return len(self.names)

    @property
    def achieved(self) -> Array:
        """Achieved values ``target + residuals`` (m,)."""
        if self._achieved is None:
            self._achieved = self.target + self.residuals
        return self._achieved

    @property
    def residual_norms(self) -> Array:
        """Euclidean norm of ``achieved - target`` per task, shape (len(names),)."""
        if self._norms is None:
            squares = self.residuals * self.residuals
            starts = [rows.start for rows in self.rows]
            self._norms = np.sqrt(np.add.reduceat(squares, starts)) if starts else _EMPTY
        return self._norms

    def residual(self, name: str) -> Array:
        """``achieved - target`` of task ``name`` (rows of that task)."""
        return self.residuals[self.rows[self.names.index(name)]]

    def __repr__(self) -> str:
        return f"TaskValues({list(self.names)}, residual norms {self.residual_norms})"


@dataclass(slots=True)
class StepTimings:
    """Wall time of the parts of one control step [s] (``time.perf_counter``).

    Attributes
    ----------
    guidance
        Law selection and evaluation.
    allocation
        Building the allocation problem and allocating (what ``alloc_time`` records).
    total
        The whole :meth:`Controller.step`.
    """

    guidance: float = 0.0
    allocation: float = 0.0
    total: float = 0.0


@dataclass(slots=True)
class ControlOutput:
    """The result of :meth:`varact.control.Controller.step`.

    Attributes
    ----------
    forces : ndarray, shape (n,)
        Commanded thrust per thruster [N]; always finite. Hold it until the next step.
    law : str
        Guidance mode: ``"C+orientation"``, ``"C"``, ``"C'"`` or ``"none"``.
    law_changed : bool
        The mode differs from the previous step's (True on the first step).
    reason : str
        Why the current mode was entered.
    status : str
        Allocation status (:class:`varact.allocation.Status`), ``"no-task"`` when no law
        applies (the thrusters are ramped down), or ``"guidance-failed"`` when guidance could
        not produce finite tasks (the thrusters are ramped down too; see ``message``).
    fallback : bool
        The allocator fell back (its solver failed).
    errors : PathErrors or None
        Path-following errors of this step (None only when guidance failed).
    info : Mapping
        Intermediate guidance values (approach angle ``delta``, ``theta_d``, ...).
    tasks : TaskValues
        Targets, achieved values and residuals of the tasks.
    finished : bool
        The target is at the end of an open path whose end behaviour is ``"stop"``.
    reached_end : bool
        After this step the target sits at the end of an open path.
    timings : StepTimings
        Where the time went.
    message : str
        Notes of the allocator (fallback reason) or the guidance failure.
    problem, result : object or None
        The :class:`~varact.allocation.AllocationProblem` and
        :class:`~varact.allocation.AllocationResult`, only when the controller was built with
        ``records=True`` (building them costs time the control step does not need).
    stack : object or None
        The guidance :class:`~varact.guidance.TaskStack`, with ``records=True``.
    """

    forces: Array
    law: str
    law_changed: bool
    reason: str
    status: str
    fallback: bool
    errors: Any
    info: Mapping[str, Any]
    tasks: TaskValues
    finished: bool = False
    reached_end: bool = False
    timings: StepTimings = field(default_factory=StepTimings)
    message: str = ""
    problem: Any = None
    result: Any = None
    stack: Any = None
