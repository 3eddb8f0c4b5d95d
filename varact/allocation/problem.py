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

import math
import operator
from collections.abc import Iterable, Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from varact._validation import as_finite_array
from varact.allocation.limits import ForceLimits, broadcast, nonnegative
from varact.allocation.task import Task
from varact.dead_zone import snap_to_edge
from varact.errors import Described, ValidationError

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
        ``h_ref sum_i effort_linear_i |f_i| / s_i`` (``h_ref`` the task scale, see
        :mod:`varact.allocation.formulation`: relative to the tasks, like the quadratic effort):
        a positive value switches a force off (exactly 0) when the others can do its work. See
        :func:`varact.allocation.efficiency_effort`.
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
    Gs, ts : ndarray
        What the QP allocators work with: the task rows in scaled, reduced forces,
        ``G[:, free] * s / 2**task_exponent``, and the targets ``target / 2**task_exponent``
        (``Gs x - ts`` is the residual divided by ``2**task_exponent``; the power of two makes
        the largest ``|Gs|`` lie in [0.5, 1), so tiny or huge task units solve alike).
    lo, hi : ndarray
        Effective bounds (N): saturation intersected with the rate-limit window.
    lost : ndarray of bool
        Lost forces (see ``efficiency``).
    notes : tuple of str
        Remarks found while validating (e.g. a rate limit that conflicts with the bounds).
    structure : tuple
        What the shape of the QPs depends on: ``n``, the number of free forces, the levels,
        where each level's rows end, the row weights (bytes) and the memory layout of
        :attr:`Gs`. Problems with equal structures share the allocators' preallocated buffers
        (:mod:`varact.allocation.hot_path`).
    """

    __slots__ = (
        "G",
        "Gs",
        "c_x",
        "e_x",
        "fixed_forces",
        "_normalised",
        "_row_norms_squared",
        "_squares",
        "free",
        "has_dead_zones",
        "has_linear_effort",
        "has_preferred",
        "h_ref",
        "hi_x",
        "lo_x",
        "scale_x",
        "structure",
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
        "_limits",
        "_buffers",
        "n",
        "notes",
        "preferred",
        "previous",
        "rate_limits",
        "row_levels",
        "row_weights",
        "target",
        "task_exponent",
        "ts",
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
        limits = ForceLimits.checked(n, lower, upper, dead_zones, rate_limits, dt, force_scale)
        effort = broadcast("effort_weight", effort_weight, n)
        if (effort <= 0).any():
            raise ValidationError(
                "effort_weight",
                "positive values (the effort regularises the problem)",
                effort,
            )
        linear = nonnegative("effort_linear", effort_linear, n, 0.0)
        preferred_a = None if preferred is None else as_finite_array("preferred", preferred, (n,))
        previous_a = (
            None if previous is None else as_finite_array("previous", previous, (n,)).copy()
        )
        if limits.step is not None and previous_a is None:
            raise ValidationError(
                "previous",
                "the previous command (N) because rate_limits are finite",
                None,
                "Pass previous=<last command>, or rate_limits=None on the first step.",
            )
        if efficiency is None:
            eff = None
        else:
            eff = as_finite_array("efficiency", efficiency, (n,))
            if (eff < 0).any() or (eff > 1).any():
                raise ValidationError("efficiency", "values in [0, 1]", eff)
        act = None if actuation is None else as_finite_array("actuation", actuation, (None, n))
        self._assemble(task_list, limits, previous_a, effort, linear, preferred_a, eff, act)

    @classmethod
    def from_checked(
        cls,
        tasks: tuple[Task, ...],
        limits: ForceLimits,
        previous: Array | None,
        effort_weight: Array,
        effort_linear: Array,
        preferred: Array | None = None,
        efficiency: Array | None = None,
        actuation: Array | None = None,
        stacked: tuple[Array, Array] | None = None,
    ) -> AllocationProblem:
        """Assemble a problem from parts that are already checked (no validation).

        For builders that validate once and build many problems, like
        :class:`~varact.allocation.ProblemBuilder`: ``tasks`` is a non-empty tuple of tasks with
        ``limits.n`` columns, ``previous`` is given when ``limits.step`` is, the effort arrays
        have shape (n,) with positive quadratic and non-negative linear weights, and
        ``efficiency`` is in [0, 1]. Anything else gives undefined results. ``stacked`` is
        ``(G, target)`` when the caller has stacked the task rows already (most important
        first, stable within a level; the tasks' arrays may be views of them).
        """
        problem = cls.__new__(cls)
        problem._assemble(tasks, limits, previous, effort_weight, effort_linear, preferred,
                          efficiency, actuation, stacked)
        return problem

    def _assemble(
        self,
        task_list: tuple[Task, ...],
        limits: ForceLimits,
        previous: Array | None,
        effort_weight: Array,
        effort_linear: Array,
        preferred: Array | None,
        efficiency: Array | None,
        actuation: Array | None,
        stacked: tuple[Array, Array] | None = None,
    ) -> None:
        n = limits.n
        self.n = n
        self.tasks = task_list
        self.lower = limits.lower
        self.upper = limits.upper
        self.dead_zones = limits.dead_zones
        self.rate_limits = limits.rate_limits
        self.dt = limits.dt
        self.force_scale = limits.force_scale
        self.effort_weight = effort_weight
        self.effort_linear = effort_linear
        self.preferred = np.zeros(n) if preferred is None else preferred
        self.previous = previous
        self.efficiency = efficiency
        self.actuation = actuation
        self._limits = limits
        self._buffers: _RefreshBuffers | None = None
        notes = self._apply_rate_window(previous)

        # tasks stacked by priority (stable)
        if len(task_list) == 1:
            ordered = list(task_list)
        else:
            ordered = sorted(task_list, key=lambda task: task.priority)
        if stacked is None:
            self.G = np.vstack([t.G for t in ordered])
            self.target = np.concatenate([t.target for t in ordered])
        else:
            self.G, self.target = stacked
        self.row_weights = np.concatenate([t.weights for t in ordered])
        levels: list[int] = []
        level_rows: list[slice] = []
        level_index: list[int] = []
        row_counts: list[int] = []
        start = row = 0
        for task in ordered:
            if not levels or task.priority != levels[-1]:
                if levels:
                    level_rows.append(slice(start, row))
                levels.append(task.priority)
                start = row
            level_index.append(len(levels) - 1)
            row_counts.append(task.n_rows)
            row += task.n_rows
        level_rows.append(slice(start, row))
        self.levels = tuple(levels)
        self.level_rows = tuple(level_rows)
        self.row_levels = np.repeat(level_index, row_counts)

        if self.efficiency is not None:
            self.lost = self.efficiency == 0.0
        else:
            self.lost = ~self.G.any(axis=0)
        self.notes = tuple(notes)
        self._prepare_scaled()

    def _apply_rate_window(self, previous: Array | None) -> list[str]:
        """Set the effective bounds ``lo, hi`` (saturation within the rate-limit window)."""
        limits = self._limits
        notes: list[str] = []
        if limits.step is not None:
            window_lo = previous - limits.step
            window_hi = previous + limits.step
            self.lo = lo = np.minimum(np.maximum(window_lo, limits.lower), limits.upper)
            self.hi = hi = np.minimum(np.maximum(window_hi, limits.lower), limits.upper)
            # a window entirely outside the bounds pins the force at a bound (lo == hi): only
            # then can there be a conflict to report
            if (lo == hi).any():
                notes = self._conflict_notes(window_lo, window_hi)
        else:
            self.lo = limits.lower
            self.hi = limits.upper
        return notes

    def _conflict_notes(self, window_lo: Array, window_hi: Array) -> list[str]:
        """The note on forces whose rate-limit window lies outside the bounds (or none)."""
        limits = self._limits
        conflict = (window_hi < limits.lower) | (window_lo > limits.upper)
        if not conflict.any():
            return []
        return ["rate limit conflicts with the bounds for force(s) "
                f"{np.flatnonzero(conflict).tolist()}: the bounds win"]

    def _refresh(self, previous: Array | None) -> None:
        """Recompute what depends on the task rows and the previous command, in place.

        The fast path of a fixed-structure control loop: the caller has written new values
        into the rows of :attr:`G` and :attr:`target` (and the same values into the tasks'
        own arrays), keeping the tasks, their priorities and weights, the efficiencies and the
        limits; ``previous`` obeys the rules of :meth:`from_checked`. The result is the problem
        :meth:`from_checked` would assemble from the same parts, to the last bit. The derived
        arrays (bounds, scaled rows, row norms) are rewritten in buffers kept by the problem,
        so a problem refreshed this way must not be shared with a caller that keeps it (or
        its arrays) between steps.
        """
        self.previous = previous
        if self.efficiency is None or self.free.size == 0:
            # the lost set follows the rows (or nothing is free): start again
            if self._limits.step is not None:
                self.notes = tuple(self._apply_rate_window(previous))
            if self.efficiency is None:
                self.lost = ~self.G.any(axis=0)
            self._prepare_scaled()
            return
        buffers = self._buffers
        if buffers is None:
            buffers = self._buffers = _RefreshBuffers(self)
        # efficiencies fixed, so is the lost set: only the rows and the rate window change
        limits = self._limits
        s = self.scale_x
        free = self.free
        all_free = buffers.all_free
        if limits.step is not None:
            window, bounds = buffers.window, buffers.bounds
            _add(previous, buffers.steps, window)  # previous -+ step
            _maximum(window, limits.lower, out=bounds)
            _minimum(bounds, limits.upper, out=bounds)
            self.lo, self.hi = buffers.lo, buffers.hi
            lo_list, hi_list = bounds.tolist()
            if any(map(operator.eq, lo_list, hi_list)):  # pinned: maybe a conflict
                self.notes = tuple(self._conflict_notes(window[0], window[1]))
            else:
                self.notes = ()
            if all_free:
                _divide(bounds, s, buffers.bounds_x)
            else:
                fixed = buffers.fixed
                for i in buffers.lost_indices:
                    fixed[i] = _nearest_to_zero(lo_list[i], hi_list[i], self.dead_zones[i])
                self.fixed_forces = fixed
                bounds.take(free, 1, buffers.bounds_x)
                _divide(buffers.bounds_x, s, buffers.bounds_x)
            self.lo_x, self.hi_x = buffers.lo_x, buffers.hi_x
        Gs = buffers.Gs
        if all_free:
            _multiply(self.G, s, Gs)
        else:
            self.G.take(free, 1, Gs)
            _multiply(Gs, s, Gs)
        self.Gs = Gs
        self._prepare_rows_in_place(buffers)

    def _rebase(self, effort_weight: Array, effort_linear: Array, efficiency: Array,
                actuation: Array) -> bool:
        """Take new efficiencies with the same lost set, in place; False if the set differs.

        For a control loop whose efficiencies change with the same thrusters lost (a thruster
        weakening): what depends on ``d`` alone (the effort arrays on the free forces, the
        efficiency and actuation kept for reporting) is replaced, the rest is kept. The caller
        then writes the rows for the new ``A`` and calls :meth:`_refresh`, which gives the
        problem :meth:`from_checked` would assemble from the same parts, to the last bit. The
        arguments obey the rules of :meth:`from_checked`.
        """
        if self.efficiency is None or self.free.size == 0 \
                or not ((efficiency == 0.0) == self.lost).all():
            return False
        self.efficiency = efficiency
        self.actuation = actuation
        self.effort_weight = effort_weight
        self.effort_linear = effort_linear
        if self.free.size == self.n:
            self.e_x = effort_weight
            self.c_x = effort_linear
        else:
            self.e_x = effort_weight[self.free]
            self.c_x = effort_linear[self.free]
        self.has_linear_effort = bool(self.c_x.any())
        return True

    def _prepare_rows_in_place(self, buffers: _RefreshBuffers) -> None:
        """:meth:`_prepare_rows` into ``buffers`` (the same arithmetic, fewer array calls).

        Large, non-finite, all-zero or out-of-range rows take :meth:`_prepare_rows` itself
        (which refuses the last two with the task named).
        """
        Gs = self.Gs
        if Gs.size > _PYTHON_MAX:
            self._prepare_rows()
            return
        values = Gs.ravel("K").tolist()
        total = sum(values)
        if not math.isfinite(total):
            self._prepare_rows()
            return
        top = max(map(abs, values))
        if top == 0.0:
            self._prepare_rows()
            return
        exponent = math.frexp(top)[1]
        target = self.target
        # max |ts| <= TARGET_RANGE with ts = target / 2**exponent (exact)
        limit = math.ldexp(TARGET_RANGE, exponent) if exponent < 700 else math.inf
        if not max(map(abs, target.tolist())) <= limit:
            self._prepare_rows()
            return
        self.task_exponent = exponent
        ts = buffers.ts
        if -1000 < exponent < 1000:  # 2**-exponent is a normal number: the product is exact
            factor = 2.0 ** -exponent
            _multiply(Gs, factor, Gs)
            _multiply(target, factor, ts)
        else:
            np.ldexp(Gs, -exponent, out=Gs)
            np.ldexp(target, -exponent, out=ts)
        self.ts = ts
        norms = buffers.norms
        _multiply(Gs, Gs, buffers.squares)
        _add.reduce(buffers.squares, 1, None, norms)
        h_ref = float(_dot(self.row_weights, norms)) / self.free.size
        self.h_ref = h_ref if h_ref > 0 else 1.0
        self._normalised = None
        self._row_norms_squared = norms
        self._squares = buffers.squares

    def _prepare_scaled(self) -> None:
        """Precompute the scaled, reduced form the QP allocators work in.

        Lost forces are removed (their value is fixed at the admissible value nearest to 0:
        0 unless the rate-limit window excludes it); the remaining ones are scaled,
        ``x = f / force_scale``, so that every variable is O(1).
        """
        lost = self.lost
        any_lost = bool(lost.any())
        if any_lost:
            free = np.flatnonzero(~lost)
            fixed = np.zeros(self.n)
            for i in np.flatnonzero(lost):
                fixed[i] = _nearest_to_zero(self.lo[i], self.hi[i], self.dead_zones[i])
            s = self.force_scale[free]
            with np.errstate(over="ignore"):  # refused in _normalise_task_scale
                self.Gs = self.G[:, free] * s
            self.lo_x = self.lo[free] / s
            self.hi_x = self.hi[free] / s
            self.xp = self.preferred[free] / s
            self.e_x = self.effort_weight[free]
            self.c_x = self.effort_linear[free]
            free_dead_zones = self.dead_zones[free]
        else:
            free = _ALL.get(self.n)
            if free is None:
                free = _ALL[self.n] = np.arange(self.n)
                free.setflags(write=False)
            fixed = _ZEROS.get(self.n)
            if fixed is None:
                fixed = _ZEROS[self.n] = np.zeros(self.n)
                fixed.setflags(write=False)
            s = self.force_scale
            with np.errstate(over="ignore"):  # refused in _normalise_task_scale
                self.Gs = self.G * s
            self.lo_x = self.lo / s
            self.hi_x = self.hi / s
            self.xp = self.preferred / s
            self.e_x = self.effort_weight
            self.c_x = self.effort_linear
            free_dead_zones = self.dead_zones
        self.free = free
        self.fixed_forces = fixed
        self.scale_x = s
        self._prepare_rows()
        #: True when some force that is not lost has a dead zone > 0.
        self.has_dead_zones = bool((free_dead_zones > 0).any())
        #: True when some free force has an L1 effort weight > 0.
        self.has_linear_effort = bool(self.c_x.any())
        #: True when some preferred force is non-zero.
        self.has_preferred = bool(self.xp.any())
        self.structure = (self.n, free.size, self.levels,
                          tuple(rows.stop for rows in self.level_rows),
                          self.row_weights.tobytes(), self.Gs.flags.c_contiguous)

    def _prepare_rows(self) -> None:
        """Normalise the task scale; row norms and task Hessian mean diagonal ``h_ref``."""
        self._normalise_task_scale()
        Gs = self.Gs
        squares = Gs * Gs
        norms_squared = squares.sum(axis=1)
        size = self.free.size
        h_ref = float(_dot(self.row_weights, norms_squared)) / size if size else 0.0
        self.h_ref = h_ref if h_ref > 0 else 1.0
        self._normalised = None
        self._row_norms_squared = norms_squared
        self._squares = squares

    def _normalise_task_scale(self) -> None:
        """Divide :attr:`Gs` and the targets by a power of two near ``max |Gs|`` (exact).

        The QPs square the task rows: rows of 1e-170 would underflow to 0 and rows of 1e200
        overflow, whatever the target. After this the largest entry of :attr:`Gs` is in [0.5, 1)
        and :attr:`ts` holds the targets divided by the same power of two, so every task scale
        representable in floating point solves alike. Refused (``ValidationError``): a task
        matrix whose product with the force scale overflows, and targets more than
        :data:`TARGET_RANGE` times what the strongest force at its scale produces.
        """
        Gs = self.Gs
        top = float(np.abs(Gs).max()) if Gs.size else 0.0
        if not np.isfinite(top):
            raise ValidationError(
                "tasks: G",
                "task rows whose product with the force scale (N) is a finite float",
                Described(f"max |G_ij s_j| overflows (force scale up to "
                          f"{float(self.force_scale.max()):g} N)"),
                "Express the task in other units or the forces in a smaller scale.",
            )
        if top == 0.0:
            self.task_exponent = 0
            self.ts = self.target
            return
        exponent = int(np.frexp(top)[1])
        self.task_exponent = exponent
        self.Gs = np.ldexp(Gs, -exponent)
        ts = np.ldexp(self.target, -exponent)
        worst = float(np.abs(ts).max()) if ts.size else 0.0
        if not worst <= TARGET_RANGE:
            row = int(np.argmax(np.abs(ts)))
            name = self._task_of_row(row)
            raise ValidationError(
                f"task {name!r}: target",
                f"at most {TARGET_RANGE:g} times max |G_ij s_j| = {top:.3g} (what the strongest "
                "force at its scale produces)",
                float(self.target[row]),
                "No admissible force comes anywhere near it: check the task's units.",
            )
        self.ts = ts

    def _task_of_row(self, row: int) -> str:
        ordered = sorted(self.tasks, key=lambda task: task.priority)
        for task in ordered:
            if row < task.n_rows:
                return task.name
            row -= task.n_rows
        return ordered[-1].name

    def _normalise(self) -> tuple[Array, Array, Array]:
        """Rows normalised for equality bands (``held``, ``Gn``, ``tn``), computed on demand.

        A row with a negligible norm (every force able to move it is lost) cannot be held.
        """
        if self._normalised is None:
            norms = np.sqrt(self._row_norms_squared)
            top = float(norms.max()) if norms.size else 0.0
            held = norms > 1e-12 * top if top > 0 else np.zeros(norms.shape, dtype=bool)
            safe = np.where(held, norms, 1.0)
            self._normalised = (held, self.Gs / safe[:, None], self.ts / safe)
        return self._normalised

    @property
    def row_norms_squared(self) -> Array:
        """Squared norms of the rows of :attr:`Gs`."""
        return self._row_norms_squared

    @property
    def squares(self) -> Array:
        """``Gs * Gs`` (elementwise), computed with the row norms."""
        return self._squares

    @property
    def held(self) -> NDArray[np.bool_]:
        """Rows whose norm is not negligible (they can be held as equalities)."""
        return self._normalise()[0]

    @property
    def Gn(self) -> Array:
        """Scaled task rows normalised to unit norm (rows that cannot be held: unchanged)."""
        return self._normalise()[1]

    @property
    def tn(self) -> Array:
        """Targets of :attr:`Gn`."""
        return self._normalise()[2]

    def forces_from_scaled(self, x: Array) -> Array:
        """Map reduced scaled variables ``x`` back to the full force vector (N).

        With dead zones, a force that unscales to just inside its dead zone (an optimum on the
        edge ``x = z / s`` comes back one ulp below ``z`` for some ``(z, s)``) is put exactly onto
        ``+-z`` (:func:`varact.dead_zone.snap_to_edge`), so that it produces thrust.
        """
        if self.free.size == self.n:
            f = x * self.scale_x
        else:
            f = self.fixed_forces.copy()
            f[self.free] = x * self.scale_x
        if self.has_dead_zones:
            f = snap_to_edge(f, self.dead_zones, self.lo, self.hi)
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

    def __getstate__(self) -> dict[str, object]:
        """Pickle every attribute but the refresh buffers (views of each other)."""
        state = {name: getattr(self, name) for name in self.__slots__ if hasattr(self, name)}
        state["_buffers"] = None
        return state

    def __setstate__(self, state: dict[str, object]) -> None:
        for name, value in state.items():
            setattr(self, name, value)

    def __repr__(self) -> str:
        names = ", ".join(f"{t.name}(p{t.priority})" for t in self.tasks)
        return f"AllocationProblem(n={self.n}, tasks=[{names}])"


#: Largest target accepted, relative to max |G_ij s_j| (see _normalise_task_scale).
TARGET_RANGE = 1e100

_add, _divide, _maximum, _minimum, _multiply = (np.add, np.divide, np.maximum, np.minimum,
                                                 np.multiply)
#: ``np.dot`` without its ``__array_function__`` dispatch (the same C function, the same BLAS)
_dot = getattr(np.dot, "_implementation", np.dot)

#: Above this many task-row entries an in-place refresh normalises them with numpy.
_PYTHON_MAX = 64


class _RefreshBuffers:
    """The arrays :meth:`AllocationProblem._refresh` rewrites in place, made at its first call.

    Each buffer has the memory layout of the array the general path would allocate (the
    allocators' BLAS products sum in an order that follows the layout).
    """

    __slots__ = ("Gs", "all_free", "bounds", "bounds_x", "fixed", "hi", "hi_x", "lo", "lo_x",
                 "lost_indices", "norms", "squares", "steps", "ts", "window")

    def __init__(self, problem: AllocationProblem) -> None:
        n, nx = problem.n, problem.free.size
        step = problem._limits.step
        if step is not None:
            self.steps = np.vstack((-step, step))
            self.window = np.empty((2, n))
            self.bounds = np.empty((2, n))
            self.lo, self.hi = self.bounds
            self.bounds_x = np.empty((2, nx))
            self.lo_x, self.hi_x = self.bounds_x
        self.all_free = nx == n
        self.fixed = problem.fixed_forces.copy()
        self.lost_indices = np.flatnonzero(problem.lost).tolist()
        self.Gs = np.empty_like(problem.Gs)
        self.squares = np.empty_like(problem.Gs)
        self.ts = np.empty_like(problem.target)
        self.norms = np.empty(problem.G.shape[0])

#: shared index and zero arrays per size (read-only)
_ALL: dict[int, NDArray[np.intp]] = {}
_ZEROS: dict[int, Array] = {}


def _nearest_to_zero(lo: float, hi: float, zone: float) -> float:
    """The admissible value of ``[lo, hi]`` (dead zone ``zone``) nearest to 0."""
    value = min(max(0.0, lo), hi)
    if value == 0.0 or abs(value) >= zone:
        return value
    edge = zone if value > 0 else -zone
    return edge if lo <= edge <= hi else value  # no admissible value: the window wins


