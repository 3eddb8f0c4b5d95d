"""The allocation problem: tasks on the forces, limits, dead zones, rate limits, effort.

An :class:`AllocationProblem` knows nothing about vehicles or paths. It holds

- the tasks ``G_k f ~ target_k`` (see :class:`~varact.allocation.Task`), grouped by priority;
- force bounds ``lower <= f <= upper`` (N), the previous command and rate limits (N/s) over a
  step ``dt`` (s), which the problem intersects with the bounds;
- dead zones ``z`` (N): each force is either 0 or ``|f_i| >= z_i``;
- an effort: a quadratic weight per thruster, a linear (L1) weight per thruster, and preferred
  forces; the efficiency vector ``d`` (for reporting, and to recognise lost thrusters ``d_i = 0``).

It validates everything once, at construction, and precomputes the stacked arrays the
allocators use, so that an allocator does not re-validate in its hot path.

Rate limits and bounds
----------------------
The effective bounds are ``clip(previous -+ rate * dt, lower, upper)``. When the previous command
lies outside ``[lower, upper]`` by more than a rate step (e.g. the limits shrank), saturation
wins over the rate limit: the window collapses onto the nearest bound, and :attr:`notes` says so.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from varact._validation import as_finite_array, as_finite_float
from varact.allocation.task import Task
from varact.errors import ValidationError

__all__ = ["AllocationProblem"]

Array = NDArray[np.float64]


class AllocationProblem:
    """A validated allocation problem with ``n`` forces.

    Parameters
    ----------
    tasks
        The tasks, any order; they are grouped by :attr:`Task.priority`.
    lower, upper
        Force bounds (N), shape ``(n,)``; ``-inf`` / ``inf`` allowed, ``lower <= upper``.
    dead_zones
        Dead zone per force (N), >= 0, shape ``(n,)``; default none.
    previous
        The previous command (N), shape ``(n,)``; needed for rate limits and warm starts.
    rate_limits
        Largest change per second (N/s), > 0, ``inf`` = none; shape ``(n,)``.
    dt
        Control step (s), > 0; needed when ``rate_limits`` has a finite entry.
    effort_weight
        Quadratic effort weight per force (dimensionless, > 0); default 1. The allocators
        minimise ``sum_i effort_weight_i ((f_i - preferred_i) / s_i)^2`` with ``s`` the
        :attr:`force_scale`.
    effort_linear
        Linear (L1) effort weight per force (dimensionless, >= 0); default 0. Adds
        ``sum_i effort_linear_i |f_i| / s_i``: a positive value switches a force off (exactly 0)
        when the others can do its work. See :func:`varact.allocation.efficiency_effort`.
    preferred
        Preferred forces (N), shape ``(n,)``; default 0.
    efficiency
        Efficiency ``d_i`` in [0, 1] of each thruster, for reporting; a force with ``d_i = 0`` is
        *lost* and the constrained allocators command it exactly 0 (or, when the rate-limit
        window excludes 0, the admissible value nearest to 0). Without it, a force whose column
        is zero in every task counts as lost.
    actuation
        Optional actuation matrix (rows x n) whose rank decides which task levels the
        ``pinv-zeta`` allocator keeps (the report's ``A``); default: the stacked task matrix.
    force_scale
        Typical force magnitude per thruster (N, > 0) used to make the effort dimensionless;
        default ``max(|lower|, |upper|)`` over the finite bounds, 1 when both are infinite.

    Attributes
    ----------
    n : int
        Number of forces.
    levels : tuple of int
        The distinct priority levels, most important first.
    G, target, row_weights : ndarray
        All task rows stacked by priority (stable within a level): ``(m, n)``, ``(m,)``, ``(m,)``.
    level_rows : tuple of slice
        Rows of :attr:`G` belonging to each level of :attr:`levels`.
    lo, hi : ndarray
        Effective bounds (N): saturation intersected with the rate-limit window.
    lost : ndarray of bool
        Lost forces (see ``efficiency``).
    notes : tuple of str
        Remarks found while validating (e.g. a rate limit that conflicts with the bounds).
    """

    __slots__ = (
        "E_x",
        "G",
        "Gs",
        "c_x",
        "e_x",
        "fixed_forces",
        "Gn",
        "free",
        "held",
        "tn",
        "has_dead_zones",
        "has_linear_effort",
        "has_preferred",
        "h_ref",
        "hi_x",
        "lo_x",
        "scale_x",
        "xp",
        "actuation",
        "dead_zones",
        "dt",
        "effort_linear",
        "effort_weight",
        "efficiency",
        "force_scale",
        "hi",
        "level_rows",
        "levels",
        "lo",
        "lost",
        "lower",
        "n",
        "notes",
        "preferred",
        "previous",
        "rate_limits",
        "row_levels",
        "row_weights",
        "target",
        "tasks",
        "upper",
    )

    def __init__(
        self,
        tasks: Iterable[Task],
        lower: ArrayLike,
        upper: ArrayLike,
        *,
        dead_zones: ArrayLike | None = None,
        previous: ArrayLike | None = None,
        rate_limits: ArrayLike | None = None,
        dt: float | None = None,
        effort_weight: float | ArrayLike = 1.0,
        effort_linear: float | ArrayLike = 0.0,
        preferred: ArrayLike | None = None,
        efficiency: ArrayLike | None = None,
        actuation: ArrayLike | None = None,
        force_scale: ArrayLike | None = None,
    ) -> None:
        task_list = tuple(tasks)
        for i, task in enumerate(task_list):
            if not isinstance(task, Task):
                raise ValidationError(
                    f"tasks[{i}]",
                    "a varact.allocation.Task",
                    type(task).__name__,
                    "Build guidance tasks into a problem with problem_from_tasks(...).",
                )
        if not task_list:
            raise ValidationError("tasks", "at least one task", "an empty list")
        n = task_list[0].n_forces
        for task in task_list:
            if task.n_forces != n:
                raise ValidationError(
                    f"task {task.name!r}: G",
                    f"{n} columns (one per force, as in task {task_list[0].name!r})",
                    f"shape {task.G.shape}",
                )
        if n < 1:
            raise ValidationError("tasks", "task matrices with at least one column", "0 columns")
        self.n = n
        self.tasks = task_list

        lower_a = as_finite_array("lower", lower, (n,), allow_inf=True).copy()
        upper_a = as_finite_array("upper", upper, (n,), allow_inf=True).copy()
        bad = lower_a > upper_a
        if bad.any():
            i = int(np.flatnonzero(bad)[0])
            raise ValidationError(
                f"lower[{i}]",
                f"a value <= upper[{i}] = {upper_a[i]:g}",
                float(lower_a[i]),
                "Each force needs lower <= upper.",
            )
        if (lower_a == np.inf).any() or (upper_a == -np.inf).any():
            raise ValidationError("lower/upper", "lower < inf and upper > -inf", (lower_a, upper_a))
        self.lower = lower_a
        self.upper = upper_a

        self.dead_zones = _nonnegative("dead_zones", dead_zones, n, 0.0)
        self.effort_weight = _broadcast("effort_weight", effort_weight, n)
        if (self.effort_weight <= 0).any():
            raise ValidationError(
                "effort_weight",
                "positive values (the effort regularises the problem)",
                self.effort_weight,
            )
        self.effort_linear = _nonnegative("effort_linear", effort_linear, n, 0.0)
        self.preferred = (
            np.zeros(n) if preferred is None else as_finite_array("preferred", preferred, (n,))
        )
        self.previous = (
            None if previous is None else as_finite_array("previous", previous, (n,)).copy()
        )
        if efficiency is None:
            self.efficiency = None
        else:
            eff = as_finite_array("efficiency", efficiency, (n,))
            if (eff < 0).any() or (eff > 1).any():
                raise ValidationError("efficiency", "values in [0, 1]", eff)
            self.efficiency = eff
        if actuation is None:
            self.actuation = None
        else:
            act = as_finite_array("actuation", actuation, (None, n))
            self.actuation = act
        if force_scale is None:
            finite_lo = np.where(np.isfinite(lower_a), np.abs(lower_a), 0.0)
            finite_hi = np.where(np.isfinite(upper_a), np.abs(upper_a), 0.0)
            scale = np.maximum(finite_lo, finite_hi)
            scale[scale <= 0] = 1.0
            self.force_scale = scale
        else:
            scale = as_finite_array("force_scale", force_scale, (n,))
            if (scale <= 0).any():
                raise ValidationError("force_scale", "positive values (N)", scale)
            self.force_scale = scale

        notes: list[str] = []
        # rate limits -> effective bounds
        lo = lower_a.copy()
        hi = upper_a.copy()
        if rate_limits is None:
            self.rate_limits = np.full(n, np.inf)
            self.dt = None if dt is None else _positive_dt(dt)
        else:
            rates = as_finite_array("rate_limits", rate_limits, (n,), allow_inf=True)
            if (rates <= 0).any():
                raise ValidationError("rate_limits", "values > 0 (N/s; inf = no limit)", rates)
            self.rate_limits = rates
            finite = np.isfinite(rates)
            if finite.any():
                if dt is None:
                    raise ValidationError(
                        "dt", "the control step (s) because rate_limits are finite", None
                    )
                self.dt = _positive_dt(dt)
                if self.previous is None:
                    raise ValidationError(
                        "previous",
                        "the previous command (N) because rate_limits are finite",
                        None,
                        "Pass previous=<last command>, or rate_limits=None on the first step.",
                    )
                step = np.where(finite, rates * self.dt, np.inf)
                window_lo = self.previous - step
                window_hi = self.previous + step
                lo = np.clip(window_lo, lower_a, upper_a)
                hi = np.clip(window_hi, lower_a, upper_a)
                conflict = (window_hi < lower_a) | (window_lo > upper_a)
                if conflict.any():
                    notes.append(
                        "rate limit conflicts with the bounds for force(s) "
                        f"{np.flatnonzero(conflict).tolist()}: the bounds win"
                    )
            else:
                self.dt = None if dt is None else _positive_dt(dt)
        self.lo = lo
        self.hi = hi

        # tasks stacked by priority (stable)
        order = sorted(range(len(task_list)), key=lambda i: task_list[i].priority)
        ordered = [task_list[i] for i in order]
        self.levels = tuple(sorted({t.priority for t in task_list}))
        self.G = np.vstack([t.G for t in ordered])
        self.target = np.concatenate([t.target for t in ordered])
        self.row_weights = np.concatenate([t.weights for t in ordered])
        row_levels = np.concatenate(
            [np.full(t.n_rows, self.levels.index(t.priority)) for t in ordered]
        )
        self.row_levels = row_levels
        bounds = np.searchsorted(row_levels, np.arange(len(self.levels) + 1))
        self.level_rows = tuple(
            slice(int(bounds[j]), int(bounds[j + 1])) for j in range(len(self.levels))
        )

        if self.efficiency is not None:
            self.lost = self.efficiency == 0.0
        else:
            self.lost = ~self.G.any(axis=0)
        self.notes = tuple(notes)
        self._prepare_scaled()

    def _prepare_scaled(self) -> None:
        """Precompute the scaled, reduced form the QP allocators work in.

        Lost forces are removed (their value is fixed at the admissible value nearest to 0:
        0 unless the rate-limit window excludes it); the remaining ones are scaled,
        ``x = f / force_scale``, so that every variable is O(1).
        """
        free = np.flatnonzero(~self.lost)
        self.free = free
        fixed = np.zeros(self.n)
        lost = self.lost
        for i in np.flatnonzero(lost):
            fixed[i] = _nearest_to_zero(self.lo[i], self.hi[i], self.dead_zones[i])
        self.fixed_forces = fixed
        s = self.force_scale[free]
        self.scale_x = s
        self.Gs = self.G[:, free] * s
        self.lo_x = self.lo[free] / s
        self.hi_x = self.hi[free] / s
        self.xp = self.preferred[free] / s
        self.e_x = self.effort_weight[free]
        self.E_x = np.diag(self.e_x)
        self.c_x = self.effort_linear[free]
        diag = (self.row_weights @ (self.Gs * self.Gs)) if free.size else np.zeros(0)
        h_ref = float(diag.mean()) if diag.size else 0.0
        self.h_ref = h_ref if h_ref > 0 else 1.0
        # rows normalised for equality bands; a row with a negligible norm cannot be held
        norms = np.sqrt((self.Gs * self.Gs).sum(axis=1))
        top = float(norms.max()) if norms.size else 0.0
        self.held = norms > 1e-12 * top if top > 0 else np.zeros(norms.shape, dtype=bool)
        safe = np.where(self.held, norms, 1.0)
        self.Gn = self.Gs / safe[:, None]
        self.tn = self.target / safe
        #: True when some force that is not lost has a dead zone > 0.
        self.has_dead_zones = bool(((self.dead_zones > 0) & ~self.lost).any())
        #: True when some free force has an L1 effort weight > 0.
        self.has_linear_effort = bool(self.c_x.any())
        #: True when some preferred force is non-zero.
        self.has_preferred = bool(self.xp.any())

    def forces_from_scaled(self, x: Array) -> Array:
        """Map reduced scaled variables ``x`` back to the full force vector (N)."""
        if self.free.size == self.n:
            return x * self.scale_x
        f = self.fixed_forces.copy()
        f[self.free] = x * self.scale_x
        return f

    # ------------------------------------------------------------------ helpers
    @property
    def n_rows(self) -> int:
        """Total number of task rows ``m``."""
        return int(self.G.shape[0])

    def level_tasks(self) -> list[list[Task]]:
        """Return the tasks grouped by level, most important first."""
        return [[t for t in self.tasks if t.priority == p] for p in self.levels]

    def achieved(self, forces: ArrayLike) -> Array:
        """Return the stacked task values ``G f`` for forces ``f`` (N)."""
        return self.G @ np.asarray(forces, dtype=float)

    def with_targets(self, targets: Sequence[ArrayLike]) -> AllocationProblem:
        """Return the same problem with new task targets (one array per task, in order)."""
        if len(targets) != len(self.tasks):
            raise ValidationError("targets", f"{len(self.tasks)} arrays", len(targets))
        tasks = [
            Task(t.name, t.G, goal, t.priority, t.weights)
            for t, goal in zip(self.tasks, targets, strict=False)
        ]
        return AllocationProblem(
            tasks,
            self.lower,
            self.upper,
            dead_zones=self.dead_zones,
            previous=self.previous,
            rate_limits=self.rate_limits,
            dt=self.dt,
            effort_weight=self.effort_weight,
            effort_linear=self.effort_linear,
            preferred=self.preferred,
            efficiency=self.efficiency,
            actuation=self.actuation,
            force_scale=self.force_scale,
        )

    def __repr__(self) -> str:
        names = ", ".join(f"{t.name}(p{t.priority})" for t in self.tasks)
        return f"AllocationProblem(n={self.n}, tasks=[{names}])"


def _nearest_to_zero(lo: float, hi: float, zone: float) -> float:
    """The admissible value of ``[lo, hi]`` (dead zone ``zone``) nearest to 0."""
    value = min(max(0.0, lo), hi)
    if value == 0.0 or abs(value) >= zone:
        return value
    edge = zone if value > 0 else -zone
    return edge if lo <= edge <= hi else value  # no admissible value: the window wins


def _broadcast(name: str, value: float | ArrayLike, n: int) -> Array:
    array = as_finite_array(name, value)
    if array.ndim == 0:
        return np.full(n, float(array))
    if array.shape != (n,):
        raise ValidationError(name, f"a scalar or an array of shape ({n},)", f"shape {array.shape}")
    return array.astype(float, copy=True)


def _nonnegative(name: str, value: float | ArrayLike | None, n: int, default: float) -> Array:
    if value is None:
        return np.full(n, default)
    array = _broadcast(name, value, n)
    if (array < 0).any():
        raise ValidationError(name, "values >= 0", array)
    return array


def _positive_dt(dt: float) -> float:
    value = as_finite_float("dt", dt)
    if value <= 0:
        raise ValidationError("dt", "a control step > 0 (s)", dt)
    return value
