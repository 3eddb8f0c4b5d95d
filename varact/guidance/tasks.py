"""Guidance output: tasks on the body accelerations, ordered by priority.

A :class:`Task` asks that ``S nu_dot_body = target`` where ``nu_dot_body = (u_dot, v_dot,
r_dot)`` [m/s^2, m/s^2, rad/s^2]. Allocation turns it into a task on the forces with
``nu_dot_body = M^-1 (A f - n)`` (DESIGN.md): it reads exactly the attributes ``name``, ``S``,
``target``, ``priority`` and ``weight``.
"""

from __future__ import annotations

import math
from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from varact._validation import as_finite_array
from varact.errors import GuidanceError, ValidationError
from varact.guidance.virtual_target import PathErrors

__all__ = ["Task", "TaskStack", "no_lateral_force_task"]


@dataclass(frozen=True, eq=False)
class Task:
    """Rows ``S`` of the body accelerations that should equal ``target``.

    Parameters
    ----------
    name
        ``"speed"``, ``"course"``, ``"orientation"``, ...
    S
        Selection matrix (k, 3) acting on ``(u_dot, v_dot, r_dot)``.
    target
        Wanted values (k,), in the units of the rows (m/s^2 for a unit row on ``u_dot``).
    priority
        Level, an integer >= 0: 0 the constraint level (rows a law's premise needs, e.g. the
        no-lateral-force row of law C'; held as equalities by the strict allocators), 1 the
        path tasks, 2 the optional ones.
    weight
        Positive weight of the rows inside their level: a scalar or (k,).
    """

    name: str
    S: NDArray[np.float64]
    target: NDArray[np.float64]
    priority: int = 1
    weight: float | NDArray[np.float64] = 1.0

    def __post_init__(self) -> None:
        S = self.S if (isinstance(self.S, np.ndarray) and self.S.dtype == float) else \
            np.asarray(self.S, dtype=float)
        if S.ndim == 1:
            S = S.reshape(1, -1)
        if S.ndim != 2 or S.shape[1] != 3 or S.shape[0] == 0:
            raise ValidationError(f"task {self.name!r} S", "an array of shape (k, 3), k >= 1",
                                  f"shape {S.shape}")
        target = np.asarray(self.target, dtype=float).reshape(-1)
        if target.shape != (S.shape[0],):
            raise ValidationError(f"task {self.name!r} target", f"shape ({S.shape[0]},)",
                                  f"shape {target.shape}")
        if not (np.isfinite(S).all() and np.isfinite(target).all()):
            raise ValidationError(f"task {self.name!r}", "finite S and target",
                                  f"S={S}, target={target}")
        if isinstance(self.priority, bool) or not isinstance(self.priority, (int, np.integer)) \
                or self.priority < 0:
            raise ValidationError(f"task {self.name!r} priority", "an integer >= 0",
                                  self.priority)
        weight = self.weight
        if np.ndim(weight) == 0:
            weight = float(weight)
            ok = np.isfinite(weight) and weight > 0
        else:
            weight = as_finite_array(f"task {self.name!r} weight", weight, (S.shape[0],))
            ok = bool((weight > 0).all())
        if not ok:
            raise ValidationError(f"task {self.name!r} weight", "positive weight(s)", self.weight)
        object.__setattr__(self, "S", S)
        object.__setattr__(self, "target", target)
        object.__setattr__(self, "priority", int(self.priority))
        object.__setattr__(self, "weight", weight)

    @classmethod
    def _trusted(cls, name: str, S: NDArray[np.float64], target: NDArray[np.float64],
                 priority: int, weight: float) -> Task:
        """Build a task from arrays made by the laws, skipping the full validation.

        For the per-step path: shapes are known, only the target's finiteness is checked.
        """
        if not all(math.isfinite(value) for value in target.tolist()):
            raise GuidanceError(f"task {name!r}: non-finite target {target}")
        return cls._unchecked(name, S, target, priority, weight)

    @classmethod
    def _unchecked(cls, name: str, S: NDArray[np.float64], target: NDArray[np.float64],
                   priority: int, weight: float) -> Task:
        """Build a task without any check: the caller has checked that ``target`` is finite.

        For the laws' per-step path (the fields are set directly, as the frozen dataclass's
        own constructor would).
        """
        task = object.__new__(cls)
        task.__dict__.update(name=name, S=S, target=target, priority=priority, weight=weight)
        return task

    @property
    def rows(self) -> int:
        """Number of rows k."""
        return self.S.shape[0]

    def residual(self, nu_dot_body: ArrayLike) -> NDArray[np.float64]:
        """Return ``S nu_dot_body - target`` for body accelerations (3,)."""
        return self.S @ np.asarray(nu_dot_body, dtype=float) - self.target


@dataclass(frozen=True, eq=False)
class TaskStack:
    """The ordered tasks of one guidance evaluation, with what produced them.

    Attributes
    ----------
    tasks
        The tasks, highest priority first.
    law
        ``"C"``, ``"C'"`` or ``"none"``.
    errors
        The path errors used (None when not applicable).
    finished
        The target is at the end of an open path whose end behaviour is ``"stop"``: the closed
        loop should stop.
    info
        Intermediate values worth logging (approach angle and its rates, ``beta_dd`` and the
        preferential-direction factor of C', ...).
    """

    tasks: tuple[Task, ...]
    law: str
    errors: PathErrors | None = None
    finished: bool = False
    info: Mapping[str, Any] = field(default_factory=dict)

    @classmethod
    def _unchecked(cls, tasks: tuple[Task, ...], law: str, errors: PathErrors | None,
                   finished: bool, info: Mapping[str, Any]) -> TaskStack:
        """Build a stack from the laws' own values, as the constructor would (per-step path)."""
        stack = object.__new__(cls)
        stack.__dict__.update(tasks=tasks, law=law, errors=errors, finished=finished, info=info)
        return stack

    def __iter__(self) -> Iterator[Task]:
        return iter(self.tasks)

    def __len__(self) -> int:
        return len(self.tasks)

    def __getitem__(self, key: int | str) -> Task:
        if isinstance(key, str):
            for task in self.tasks:
                if task.name == key:
                    return task
            raise KeyError(f"no task named {key!r}; tasks: {self.names}")
        return self.tasks[key]

    @property
    def names(self) -> tuple[str, ...]:
        """Task names in order."""
        return tuple(task.name for task in self.tasks)

    @property
    def priorities(self) -> tuple[int, ...]:
        """Distinct priority levels, highest (0 or 1) first."""
        return tuple(sorted({task.priority for task in self.tasks}))

    def level(self, priority: int) -> tuple[NDArray[np.float64], NDArray[np.float64],
                                            NDArray[np.float64]]:
        """Stack the tasks of one level: ``(S, target, weights)`` with one weight per row."""
        chosen = [task for task in self.tasks if task.priority == priority]
        if not chosen:
            raise KeyError(f"no task at priority {priority}; levels: {self.priorities}")
        S = np.vstack([task.S for task in chosen])
        target = np.concatenate([task.target for task in chosen])
        weights = np.concatenate([np.broadcast_to(task.weight, (task.rows,)) for task in chosen])
        return S, target, weights

    def residuals(self, nu_dot_body: ArrayLike) -> dict[str, NDArray[np.float64]]:
        """Residual of every task for body accelerations (3,), by name."""
        return {task.name: task.residual(nu_dot_body) for task in self.tasks}


def no_lateral_force_task(w: NDArray[np.float64], lateral_inertia: NDArray[np.float64],
                          bias: NDArray[np.float64], A: ArrayLike, weight: float) -> Task | None:
    """The hard ``lateral`` row of a one-axis law: no force across the axis, or None if moot.

    ``(w^T M / |w^T M|) nu_dot = -w^T n / |w^T M|`` at priority 0, with ``w`` the unit body
    direction across the axis, ``lateral_inertia = w^T M`` and ``bias = n(state)``; None when
    no column of ``A`` (3 x n) pushes across the axis by more than ``1e-9`` of the strongest
    push (the laws' exactly colinear case is then left as it was).
    """
    matrix = np.asarray(A, dtype=float)
    across = np.abs(w @ matrix)
    top = float(np.abs(matrix[:2]).max()) if matrix.size else 0.0
    if top <= 0.0 or float(across.max()) <= 1e-9 * top:
        return None
    size = float(np.linalg.norm(lateral_inertia))
    return Task._trusted("lateral", (lateral_inertia / size).reshape(1, 3),
                         np.array([-float(w @ bias) / size]), 0, weight)


class LateralRow:
    """The hard ``lateral`` row of a one-axis law, split for the per-step path.

    :func:`no_lateral_force_task` in two parts: :meth:`row`, the selection
    ``w^T M / |w^T M|`` for an actuation ``A`` (None when no thruster pushes across the
    axis), computed again only when the entries of ``A`` change; and :meth:`task`, the task
    with its target ``-w^T n / |w^T M|`` for the bias ``n``.

    Parameters
    ----------
    w
        The unit body direction across the axis (3,).
    lateral_inertia
        ``w^T M`` (3,).
    """

    def __init__(self, w: NDArray[np.float64], lateral_inertia: NDArray[np.float64]) -> None:
        self.w = w
        self.lateral_inertia = lateral_inertia
        self.size = float(np.linalg.norm(lateral_inertia))
        self._key: tuple[Any, bytes] | None = None
        self._S: NDArray[np.float64] | None = None

    def row(self, A: ArrayLike) -> NDArray[np.float64] | None:
        """The selection for ``A`` (3 x n), or None when the row is moot."""
        matrix = np.asarray(A, dtype=float)
        key = (matrix.shape, matrix.tobytes())
        if key != self._key:
            probe = no_lateral_force_task(self.w, self.lateral_inertia, np.zeros(3), matrix, 1.0)
            self._S = None if probe is None else probe.S
            self._key = key
        return self._S

    def task(self, S: NDArray[np.float64], bias: Any, weight: float) -> Task:
        """The ``lateral`` task on the selection ``S`` (from :meth:`row`) for the bias ``n``."""
        w = self.w
        target = -float(w[0] * bias[0] + w[1] * bias[1] + w[2] * bias[2]) / self.size
        if not math.isfinite(target):
            raise GuidanceError(f"task 'lateral': non-finite target {np.array([target])}")
        return Task._unchecked("lateral", S, np.array([target]), 0, weight)
