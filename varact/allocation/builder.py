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

from collections.abc import Iterable
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from varact._validation import as_finite_array
from varact.allocation.effort import efficiency_effort
from varact.allocation.problem import AllocationProblem
from varact.allocation.task import Task
from varact.errors import ValidationError

__all__ = ["guidance_tasks", "problem_from_tasks", "problem_from_vehicle"]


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
    effort
        ``"uniform"`` (weight 1), ``"efficiency"`` (weights from
        :func:`~varact.allocation.efficiency_effort`) or an array of quadratic weights (n,).
    effort_linear
        With ``effort="efficiency"``: the scale of the L1 weight on the wasted part of a weak
        thruster's force; otherwise the L1 weights themselves (scalar or (n,)).
    effort_cap
        Cap of the efficiency weights.
    """
    A_arr = as_finite_array("A", A, (None, None))
    r, n = A_arr.shape
    if M_inv is not None:
        Minv = as_finite_array("M_inv", M_inv, (r, r))
    elif M is not None:
        M_arr = as_finite_array("M", M, (r, r))
        try:
            Minv = np.linalg.inv(M_arr)
        except np.linalg.LinAlgError:
            raise ValidationError("M", "an invertible inertia matrix", M_arr) from None
    else:
        raise ValidationError("M", "the inertia matrix (or M_inv=...)", None)
    n_vec = as_finite_array("bias", bias, (r,))
    MinvA = Minv @ A_arr
    Minv_n = Minv @ n_vec
    tasks = []
    for item in guidance_tasks(task_stack):
        name = str(item.name)
        S = as_finite_array(f"task {name!r}: S", item.S)
        if S.ndim == 1:
            S = S.reshape(1, -1)
        if S.ndim != 2 or S.shape[1] != r:
            raise ValidationError(
                f"task {name!r}: S", f"an array of shape (k, {r})", f"shape {S.shape}"
            )
        target = as_finite_array(f"task {name!r}: target", item.target).reshape(-1)
        if target.shape != (S.shape[0],):
            raise ValidationError(
                f"task {name!r}: target", f"shape ({S.shape[0]},)", f"shape {target.shape}"
            )
        tasks.append(
            Task(
                name,
                S @ MinvA,
                target + S @ Minv_n,
                int(item.priority),
                getattr(item, "weight", 1.0),
            )
        )
    if isinstance(effort, str):
        if effort == "uniform":
            weight: Any = 1.0
            linear: Any = effort_linear
        elif effort == "efficiency":
            if efficiency is None:
                raise ValidationError(
                    "efficiency",
                    "the efficiencies d (n,)",
                    None,
                    "effort='efficiency' needs efficiency=...",
                )
            scale = as_finite_array("effort_linear", effort_linear)
            if scale.ndim:
                raise ValidationError("effort_linear", "a scalar with effort='efficiency'", scale)
            weight, linear = efficiency_effort(efficiency, linear=float(scale), cap=effort_cap)
        else:
            raise ValidationError("effort", "'uniform', 'efficiency' or an array", effort)
    else:
        weight = effort
        linear = effort_linear
    return AllocationProblem(
        tasks,
        lower,
        upper,
        dead_zones=dead_zones,
        previous=previous,
        rate_limits=rate_limits,
        dt=dt,
        effort_weight=weight,
        effort_linear=linear,
        preferred=preferred,
        efficiency=efficiency,
        actuation=A_arr,
        force_scale=force_scale,
    )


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
