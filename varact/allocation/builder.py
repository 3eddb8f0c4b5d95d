"""Build an allocation problem from the plant's dynamics and a guidance task stack.

With body accelerations ``nu_dot = M^-1 (A f - n)`` every guidance task row ``y = S nu_dot`` is
affine in the forces, ``y = G f + g`` with ``G = S M^-1 A`` and ``g = -S M^-1 n``, so the
allocation target of a guidance target ``y_d`` is ``y_d - g`` (DESIGN.md, allocation).

Guidance tasks are duck-typed: any object with ``name``, ``S`` (k x r selection on the body
accelerations, r = 3 in the plane), ``target`` (k,), ``priority`` (int, 1 = highest) and
``weight`` (scalar or (k,)). A stack is a list of them, or an object with a ``.tasks``
attribute, or a single task.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from varact._validation import as_finite_array, check_positive
from varact.allocation.effort import checked_efficiency_effort
from varact.allocation.limits import ForceLimits, broadcast, nonnegative
from varact.allocation.problem import AllocationProblem
from varact.allocation.task import Task
from varact.errors import ValidationError

__all__ = ["ProblemBuilder", "guidance_tasks", "problem_from_tasks", "problem_from_vehicle"]


def guidance_tasks(task_stack: Any) -> list[Any]:
    """Return the guidance task objects of ``task_stack`` as a list (see module docstring)."""
    if hasattr(task_stack, "tasks"):
        items = list(task_stack.tasks)
    elif hasattr(task_stack, "S") and hasattr(task_stack, "target"):
        items = [task_stack]
    elif isinstance(task_stack, Iterable):
        items = list(task_stack)
    else:
        raise ValidationError(
            "task_stack",
            "a guidance task stack (.tasks), a list of tasks, or one task",
            type(task_stack).__name__,
        )
    for i, item in enumerate(items):
        missing = [a for a in ("name", "S", "target", "priority") if not hasattr(item, a)]
        if missing:
            raise ValidationError(
                f"task_stack[{i}]",
                "an object with name, S, target, priority and weight",
                f"{type(item).__name__} without {missing}",
            )
    return items


class ProblemBuilder:
    """Builds the allocation problems of one vehicle, control step after control step.

    Everything that does not change between steps (bounds, dead zones, rate limits, the control
    step, ``M^-1``, the effort rule) is validated once, here; :meth:`build` then only checks the
    per-step inputs (finite, right shapes) and assembles the problem. :func:`problem_from_tasks`
    is this builder used once.

    Parameters
    ----------
    lower, upper
        Force bounds (N), (n,).
    M, M_inv
        Inertia matrix (r x r, kg and kg m^2) or its inverse (one of them).
    dead_zones, rate_limits, dt, preferred, force_scale
        As for :class:`~varact.allocation.AllocationProblem`.
    effort
        ``"uniform"`` (weight 1), ``"efficiency"`` (weights from
        :func:`~varact.allocation.efficiency_effort`, recomputed only when ``d`` changes: a
        quadratic weight of 1, since the rows already carry ``d`` and the commanded force is
        priced once, and the L1 weight on the wasted part) or an array of quadratic weights
        (n,).
    effort_linear
        With ``effort="efficiency"``: the scale of the L1 weight on the wasted part of a weak
        thruster's force; otherwise the L1 weights themselves (scalar or (n,)).
    effort_cap
        Cap of the efficiency weights' L1 factor ``1 / d_i - 1``, >= 1.
    """

    def __init__(
        self,
        lower: ArrayLike,
        upper: ArrayLike,
        *,
        M: ArrayLike | None = None,
        M_inv: ArrayLike | None = None,
        dead_zones: ArrayLike | None = None,
        rate_limits: ArrayLike | None = None,
        dt: float | None = None,
        effort: str | ArrayLike = "uniform",
        effort_linear: float | ArrayLike = 0.0,
        effort_cap: float = 1e4,
        preferred: ArrayLike | None = None,
        force_scale: ArrayLike | None = None,
    ) -> None:
        n = np.shape(lower)[0] if np.ndim(lower) == 1 else None
        if n is None:
            raise ValidationError("lower", "an array of shape (n,)", np.shape(lower))
        self.n = int(n)
        if M_inv is not None:
            Minv = as_finite_array("M_inv", M_inv, (None, None))
        elif M is not None:
            M_arr = as_finite_array("M", M, (None, None))
            try:
                Minv = np.linalg.inv(M_arr)
            except np.linalg.LinAlgError:
                raise ValidationError("M", "an invertible inertia matrix", M_arr) from None
        else:
            raise ValidationError("M", "the inertia matrix (or M_inv=...)", None)
        if Minv.shape[0] != Minv.shape[1]:
            raise ValidationError("M_inv", "a square matrix", f"shape {Minv.shape}")
        self.M_inv = Minv
        self.r = int(Minv.shape[0])
        self.limits = ForceLimits.checked(self.n, lower, upper, dead_zones, rate_limits, dt,
                                          force_scale)
        self.preferred = None if preferred is None else as_finite_array(
            "preferred", preferred, (self.n,))
        self._effort_cap = check_positive("effort_cap", effort_cap)
        if self._effort_cap < 1:
            raise ValidationError("effort_cap", "a value >= 1 (the largest 1 / d_i - 1)",
                                  self._effort_cap)
        if isinstance(effort, str):
            if effort not in ("uniform", "efficiency"):
                raise ValidationError("effort", "'uniform', 'efficiency' or an array", effort)
            self.effort = effort
        else:
            self.effort = "given"
        if self.effort == "efficiency":
            scale = as_finite_array("effort_linear", effort_linear)
            if scale.ndim:
                raise ValidationError("effort_linear", "a scalar with effort='efficiency'", scale)
            self._linear_scale = float(scale)
            if self._linear_scale < 0:
                raise ValidationError("effort_linear", "a value >= 0", self._linear_scale)
            self._weights: tuple[NDArray[np.float64], NDArray[np.float64]] | None = None
            self._weights_for: bytes | None = None
            ones, zeros = np.ones(self.n), np.zeros(self.n)
            ones.setflags(write=False)
            zeros.setflags(write=False)
            self._no_linear = (ones, zeros)
        else:
            weight = broadcast("effort_weight", 1.0 if self.effort == "uniform" else effort,
                               self.n)
            if (weight <= 0).any():
                raise ValidationError(
                    "effort", "positive weights (the effort regularises the problem)", weight)
            linear = nonnegative("effort_linear", effort_linear, self.n, 0.0)
            weight.setflags(write=False)
            linear.setflags(write=False)
            self._weights = (weight, linear)

    def _effort(self, efficiency: NDArray[np.float64] | None):
        if self.effort != "efficiency":
            return self._weights
        if efficiency is None:
            raise ValidationError("efficiency", "the efficiencies d (n,)", None,
                                  "effort='efficiency' needs efficiency=...")
        if self._linear_scale == 0.0:
            # efficiency_effort's values whatever d: ones, and 0 times a finite factor >= 0
            return self._no_linear
        key = efficiency.tobytes()
        if key != self._weights_for:
            # d is checked by the caller (build, or the controller), linear and cap here
            weight, linear = checked_efficiency_effort(efficiency, self._linear_scale,
                                                       self._effort_cap)
            weight.setflags(write=False)  # shared by every problem built with this d
            linear.setflags(write=False)
            self._weights = (weight, linear)
            self._weights_for = key
        return self._weights

    def build(
        self,
        task_stack: Any,
        bias: ArrayLike,
        A: ArrayLike,
        previous: ArrayLike | None = None,
        efficiency: ArrayLike | None = None,
    ) -> AllocationProblem:
        """The problem of ``task_stack`` for bias ``n(nu)`` (r,) and actuation ``A`` (r x n).

        ``previous`` is the last command (N), required when rate limits apply; ``efficiency``
        is ``d`` (n,), for reporting, lost-thruster handling and the efficiency effort.
        """
        r, n = self.r, self.n
        A_arr = as_finite_array("A", A, (r, n))
        n_vec = as_finite_array("bias", bias, (r,))
        previous_a = None if previous is None else as_finite_array("previous", previous, (n,))
        if self.limits.step is not None and previous_a is None:
            raise ValidationError(
                "previous", "the previous command (N) because rate_limits are finite", None,
                "Pass previous=<last command>, or rate_limits=None on the first step.")
        if efficiency is None:
            d = None
        else:
            d = as_finite_array("efficiency", efficiency, (n,))
            if d.min() < 0 or d.max() > 1:
                raise ValidationError("efficiency", "values in [0, 1]", d)
        rows = []
        for item in guidance_tasks(task_stack):
            name = str(item.name)
            S = as_finite_array(f"task {name!r}: S", item.S)
            if S.ndim == 1:
                S = S.reshape(1, -1)
            if S.ndim != 2 or S.shape[1] != r:
                raise ValidationError(
                    f"task {name!r}: S", f"an array of shape (k, {r})", f"shape {S.shape}"
                )
            k = S.shape[0]
            target = as_finite_array(f"task {name!r}: target", item.target).reshape(-1)
            if target.shape != (k,):
                raise ValidationError(
                    f"task {name!r}: target", f"shape ({k},)", f"shape {target.shape}"
                )
            priority = item.priority
            if isinstance(priority, bool) or not isinstance(priority, (int, np.integer)) \
                    or priority < 0:
                raise ValidationError(f"task {name!r}: priority", "an integer >= 0", priority)
            weight = getattr(item, "weight", 1.0)
            if type(weight) is float and weight > 0.0 and weight != math.inf:
                weights = np.full(k, weight)
            else:
                weight = as_finite_array(f"task {name!r}: weight", weight)
                weights = np.full(k, float(weight)) if weight.ndim == 0 else weight.reshape(-1)
                if weights.shape != (k,) or (weights <= 0).any():
                    raise ValidationError(f"task {name!r}: weight",
                                          f"a positive scalar or ({k},) array", weight)
            rows.append((name, S, target, int(priority), weights))
        if not rows:
            raise ValidationError("tasks", "at least one task", "an empty task stack")
        G, t, slices = stacked_rows([row[1] for row in rows], [row[2] for row in rows],
                                    [row[3] for row in rows], self.M_inv @ A_arr,
                                    self.M_inv @ n_vec)
        tasks = tuple(Task.from_checked(name, G[rows_i], t[rows_i], priority, weights)
                      for (name, _S, _target, priority, weights), rows_i
                      in zip(rows, slices, strict=True))
        weight, linear = self._effort(d)
        return AllocationProblem.from_checked(tasks, self.limits, previous_a, weight, linear,
                                              self.preferred, d, A_arr, stacked=(G, t))


def stacked_rows(S_list: list[Any], targets: list[Any], priorities: list[int], MinvA: Any,
                 Minv_n: Any) -> tuple[Any, Any, list[slice]]:
    """The task rows on the forces, stacked by priority: ``G = S M^-1 A``, ``t = y_d + S M^-1 n``.

    The selections ``S`` (k x r) of all tasks are stacked most important first (stable within
    a level) and multiplied once, so that :class:`~varact.control.workspace.ProblemWorkspace`,
    which refills the same stack in place, computes the same rows to the last bit. Returns
    ``G`` (m x n), ``t`` (m,) and the rows of each task (input order).
    """
    order = sorted(range(len(priorities)), key=lambda i: priorities[i])
    slices: list[slice] = [slice(0, 0)] * len(order)
    start = 0
    for i in order:
        size = S_list[i].shape[0]
        slices[i] = slice(start, start + size)
        start += size
    S = np.concatenate([S_list[i] for i in order])
    G = np.dot(S, MinvA)
    t = np.concatenate([targets[i] for i in order]) + np.dot(S, Minv_n)
    return G, t, slices


def problem_from_tasks(
    task_stack: Any,
    M: ArrayLike | None,
    bias: ArrayLike,
    A: ArrayLike,
    lower: ArrayLike,
    upper: ArrayLike,
    *,
    M_inv: ArrayLike | None = None,
    dead_zones: ArrayLike | None = None,
    previous: ArrayLike | None = None,
    rate_limits: ArrayLike | None = None,
    dt: float | None = None,
    efficiency: ArrayLike | None = None,
    effort: str | ArrayLike = "uniform",
    effort_linear: float | ArrayLike = 0.0,
    effort_cap: float = 1e4,
    preferred: ArrayLike | None = None,
    force_scale: ArrayLike | None = None,
) -> AllocationProblem:
    """Build the :class:`AllocationProblem` of a guidance task stack.

    A one-off :class:`ProblemBuilder`; build many problems of one vehicle with a builder.

    Parameters
    ----------
    task_stack
        Guidance tasks on the body accelerations (module docstring).
    M
        Inertia matrix (r x r, kg and kg m^2); or None with ``M_inv`` given.
    bias
        Bias vector ``n(nu)`` of ``M nu_dot + n = A f`` (r,), N and N m.
    A
        Actuation matrix (r x n) including efficiencies, ``A = A' diag(d)``.
    lower, upper
        Force bounds (N), (n,).
    M_inv
        Inverse inertia matrix, used instead of inverting ``M``.
    dead_zones, previous, rate_limits, dt, preferred, force_scale
        As for :class:`AllocationProblem`.
    efficiency
        ``d`` (n,), for reporting, lost-thruster handling and ``effort="efficiency"``.
    effort, effort_linear, effort_cap
        As for :class:`ProblemBuilder`.
    """
    A_arr = as_finite_array("A", A, (None, None))
    r = A_arr.shape[0]
    if M_inv is not None:
        M_inv = as_finite_array("M_inv", M_inv, (r, r))
    elif M is not None:
        M = as_finite_array("M", M, (r, r))
    lower = as_finite_array("lower", lower, (A_arr.shape[1],), allow_inf=True)
    builder = ProblemBuilder(lower, upper, M=M, M_inv=M_inv, dead_zones=dead_zones,
                             rate_limits=rate_limits, dt=dt, effort=effort,
                             effort_linear=effort_linear, effort_cap=effort_cap,
                             preferred=preferred, force_scale=force_scale)
    return builder.build(task_stack, bias, A_arr, previous, efficiency)


def problem_from_vehicle(
    vehicle: Any,
    t: float,
    state: ArrayLike,
    task_stack: Any,
    *,
    previous: ArrayLike | None = None,
    dt: float | None = None,
    efficiency: ArrayLike | None = None,
    **options: Any,
) -> AllocationProblem:
    """Build the problem for a plant vehicle at time ``t`` (s) and state ``state``.

    Uses the vehicle's ``dynamics.M_inv``, ``dynamics.bias(state)``,
    ``actuation_matrix(t, state, efficiency)``, ``efficiency_at(t, state)``, ``lower``,
    ``upper``, ``dead_zones`` and ``rate_limits`` (duck-typed; see the plant API). Rate limits
    apply only when ``previous`` and ``dt`` are given. Other options go to
    :func:`problem_from_tasks`.
    """
    state = np.asarray(state, dtype=float)
    d = vehicle.efficiency_at(t, state) if efficiency is None else np.asarray(efficiency, float)
    A = vehicle.actuation_matrix(t, state, efficiency=d)
    rates = np.asarray(vehicle.rate_limits, dtype=float)
    use_rates = previous is not None and dt is not None and np.isfinite(rates).any()
    return problem_from_tasks(
        task_stack,
        None,
        vehicle.dynamics.bias(state),
        A,
        vehicle.lower,
        vehicle.upper,
        M_inv=vehicle.dynamics.M_inv,
        dead_zones=vehicle.dead_zones,
        previous=previous,
        rate_limits=rates if use_rates else None,
        dt=dt,
        efficiency=d,
        **options,
    )
