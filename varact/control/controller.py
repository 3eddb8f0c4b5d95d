"""The controller: guidance, the allocation problem and the allocator as one object.

:class:`Controller` is what runs once per control period on a vehicle, in a simulator, or in
someone else's loop: ``step(t, state, efficiency_estimate)`` reads the state, lets the path
follower pick the law the believed actuation allows and evaluate its tasks, turns them into an
allocation problem with the vehicle's constants, allocates, and advances the virtual target by
one control period. It returns a :class:`~varact.control.ControlOutput`.

Everything constant (the vehicle's limits, dead zones, rate limits, inertia, the allocator and
its options, the control period) is validated when the controller is built; ``step`` checks
only what a caller hands it every period (state and efficiencies: finite, right shape, d in
[0, 1]) and reuses its buffers. The controller owns its mutable state (target arc length,
previous command, last law, the allocator's warm start); :meth:`Controller.reset` starts
afresh. It holds no global state and pickles (a restored controller has no warm start, which
changes nothing but the solver's first iterations).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from time import perf_counter
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from varact import allocation as _allocation
from varact._validation import as_finite_array, as_finite_float, check_positive
from varact.allocation import Allocator, ProblemBuilder, Status
from varact.allocation.base import FunctionAllocator
from varact.control.output import ControlOutput, StepTimings, TaskValues
from varact.control.workspace import ProblemWorkspace
from varact.errors import GuidanceError, ValidationError
from varact.guidance import LawC, LawCPrime, PathFollower
from varact.guidance._state import has_bias_terms
from varact.guidance.paths import Path

__all__ = ["Controller", "as_allocator", "as_follower"]

Array = NDArray[np.float64]
_FLOAT = np.dtype(np.float64)
#: ``np.dot`` without its ``__array_function__`` dispatch (the same C function, the same BLAS)
_dot = getattr(np.dot, "_implementation", np.dot)
_smallest, _largest = np.minimum.reduce, np.maximum.reduce

#: status of a step whose guidance could not produce finite tasks
GUIDANCE_FAILED = "guidance-failed"
#: status of a step where no law applies (thrusters ramped down)
NO_TASK = "no-task"


def as_follower(guidance: Any, dynamics: Any, law: Any = "auto") -> PathFollower:
    """Return a :class:`~varact.guidance.PathFollower` for ``guidance``.

    Parameters
    ----------
    guidance
        A ready follower, a :class:`~varact.guidance.LawC` / :class:`LawCPrime` (always run),
        or a path (followed with ``law``).
    dynamics
        The vehicle's dynamics model (law C' needs it).
    law
        ``"auto"``, ``"C"`` or ``"C'"`` when ``guidance`` is a path; a follower or law object
        is also accepted here (then ``guidance`` may be None).
    """
    if isinstance(law, (PathFollower, LawC, LawCPrime)):
        guidance = law
    if isinstance(guidance, PathFollower):
        return guidance
    if isinstance(guidance, (LawC, LawCPrime)):
        return PathFollower.with_law(guidance, dynamics)
    if isinstance(guidance, Path):
        if not isinstance(law, str):
            raise ValidationError("law", "'auto', 'C', \"C'\", a PathFollower, LawC or LawCPrime",
                                  law)
        return PathFollower(guidance, dynamics, law=law)
    if guidance is None:
        raise ValidationError("path", "a path when the law is given by name", None)
    raise ValidationError("guidance", "a Path, a PathFollower, a LawC or a LawCPrime", guidance)


def as_allocator(allocator: Any, options: Mapping[str, Any] | None = None) -> Allocator:
    """Return an allocator object for a registered name (with ``options``) or an object."""
    if isinstance(allocator, str):
        return _allocation.get(allocator, **dict(options or {}))
    if options:
        raise ValidationError("allocator_options", "no options with an allocator object",
                              options)
    if not isinstance(allocator, Allocator):
        raise ValidationError("allocator", "a registered name or a varact Allocator", allocator)
    return allocator


def _check_dead_zones_reachable(dead_zones: Array, rate_limits: Array, names: list[str],
                                dt: float) -> None:
    """Refuse a thruster whose dead zone cannot be crossed from 0 within one control step.

    From zero thrust, a command must reach ``dead_zone`` in one step to produce anything; with
    ``rate_limit * dt < dead_zone`` no admissible command does, and the thruster stays off for
    the whole run without any allocator being at fault.
    """
    reach = rate_limits * dt
    blocked = (dead_zones > 0) & (reach < dead_zones)
    if blocked.any():
        i = int(np.flatnonzero(blocked)[0])
        raise ValidationError(
            f"thrusters[{i}] ({names[i]}).dead_zone",
            f"a dead zone <= rate_limit * dt = {reach[i]:g} N (the most a command can change "
            f"in one control step of {dt:g} s)", float(dead_zones[i]),
            "Raise the rate limit or lower the control rate, or the thruster can never start.")


class Controller:
    """Path following with variable actuation, one control step at a time.

    Parameters
    ----------
    vehicle
        A :class:`~varact.plant.Vehicle` (or any object with ``geometry`` (3 x n),
        ``lower``, ``upper``, ``dead_zones``, ``rate_limits`` (n,), ``thruster_names`` and
        ``dynamics`` with ``M_inv`` and ``bias(state)``). Only these are kept: the
        controller never sees the true efficiencies.
    guidance
        The path (followed with ``law``), a :class:`~varact.guidance.PathFollower` (gains,
        orientation target, selector), or a :class:`~varact.guidance.LawC` /
        :class:`~varact.guidance.LawCPrime` to run whatever the actuation.
    allocator
        A registered allocator name (``"qp"``, ``"hqp"``, ``"pinv-zeta"``, ...) or an
        :class:`~varact.allocation.Allocator` object (a third-party one is fine).
    law
        ``"auto"`` (the selector picks C or C' from the actuation at every step), ``"C"`` or
        ``"C'"``, when ``guidance`` is a path.
    allocator_options
        Options of a named allocator (e.g. ``{"solver": "quadprog"}``).
    control_rate
        Control frequency [Hz]: the target advances by ``1 / control_rate`` per step and rate
        limits apply over that period.
    effort, effort_linear
        Effort of the allocation problem (see :class:`~varact.allocation.ProblemBuilder`).
    records
        Also return the guidance task stack, the allocation problem and the allocation result
        in every :class:`ControlOutput` (slower: the objects are built every step).
    current_observer
        Optional :class:`~varact.control.CurrentObserver`: updated at the top of every step
        from the state and the last command, its ``model`` (the dynamics in the estimated
        current; built on ``vehicle.dynamics`` if the observer has none) replaces
        ``vehicle.dynamics`` for the guidance and the allocation problem. A ready follower
        must be built on that model.

    Attributes
    ----------
    follower : PathFollower
        The guidance (its ``s`` is the target's arc length).
    allocator : Allocator
        The allocator.
    dt : float
        Control period [s].
    n : int
        Number of thrusters.
    """

    def __init__(
        self,
        vehicle: Any,
        guidance: Any,
        allocator: str | Allocator = "qp",
        *,
        law: Any = "auto",
        allocator_options: Mapping[str, Any] | None = None,
        control_rate: float = 100.0,
        effort: str = "efficiency",
        effort_linear: float = 0.0,
        records: bool = False,
        current_observer: Any = None,
    ) -> None:
        try:
            geometry = vehicle.geometry
            dynamics = vehicle.dynamics
            lower, upper = vehicle.lower, vehicle.upper
        except AttributeError:
            raise ValidationError("vehicle", "a varact.plant.Vehicle", vehicle) from None
        self.geometry = as_finite_array("vehicle.geometry", geometry, (3, None))
        self.n = int(self.geometry.shape[1])
        n = self.n
        self.lower = as_finite_array("vehicle.lower", lower, (n,), allow_inf=True)
        self.upper = as_finite_array("vehicle.upper", upper, (n,), allow_inf=True)
        self.dead_zones = as_finite_array("vehicle.dead_zones",
                                          getattr(vehicle, "dead_zones", np.zeros(n)), (n,))
        self.rate_limits = as_finite_array(
            "vehicle.rate_limits", getattr(vehicle, "rate_limits", np.full(n, np.inf)), (n,),
            allow_inf=True)
        self.thruster_names = list(getattr(vehicle, "thruster_names",
                                           [f"T{i}" for i in range(n)]))
        self.current_observer = current_observer  # varact.control.CurrentObserver or None
        if current_observer is not None:  # guidance and problem use the estimated current
            dynamics = current_observer.bind(dynamics)
        self.dynamics = dynamics
        self._bias_terms = has_bias_terms(dynamics)
        self.follower = as_follower(guidance, dynamics, law)
        if current_observer is not None and self.follower.dynamics is not dynamics:
            raise ValidationError("guidance", "a follower built on current_observer.model",
                                  repr(self.follower.dynamics), "Build the PathFollower "
                                  "(or law) on observer.bind(dynamics), or pass the path.")
        self.allocator = as_allocator(allocator, allocator_options)
        self.allocator_name = getattr(self.allocator, "name", str(allocator))
        self.control_rate = check_positive("control_rate", control_rate)
        self.dt = 1.0 / self.control_rate
        _check_dead_zones_reachable(self.dead_zones, self.rate_limits, self.thruster_names,
                                    self.dt)
        has_rates = bool(np.isfinite(self.rate_limits).any())
        self._ramp = self.rate_limits * self.dt
        self.builder = ProblemBuilder(
            self.lower, self.upper, M_inv=dynamics.M_inv, dead_zones=self.dead_zones,
            rate_limits=self.rate_limits if has_rates else None,
            dt=self.dt if has_rates else None, effort=effort, effort_linear=effort_linear)
        self.records = bool(records)
        # varact's own allocators never keep a problem between calls, so one problem per task
        # structure can be refilled in place; a third-party allocator gets a new problem every
        # step (it may keep references), as do callers asking for full records
        self._reuse = (not self.records
                       and type(self.allocator).__module__.startswith("varact.allocation")
                       and not isinstance(self.allocator, FunctionAllocator))
        self._ones = np.ones(n)
        self._ones.setflags(write=False)
        self._shape = (n,)
        self.reset()

    # ------------------------------------------------------------------ state
    def reset(self, state: ArrayLike | None = None, s: float | None = None,
              previous_command: ArrayLike | None = None) -> None:
        """Start afresh: no previous command, no law yet, the allocator's warm start dropped.

        Parameters
        ----------
        state
            The vehicle state ``[x, y, theta_m, u, v, r]``: the target starts at the point of
            the path closest to it (or at ``s``). Without a state the target is placed at the
            first :meth:`step`.
        s
            Initial target arc length [m].
        previous_command
            The thrust currently commanded [N] (default zero), from which rate limits count.
        """
        self._previous = np.zeros(self.n) if previous_command is None else \
            as_finite_array("previous_command", previous_command, (self.n,)).copy()
        self._mode: str | None = None
        self._d_key: bytes | None = None
        self._A: Array | None = None
        self._workspace: ProblemWorkspace | None = None
        if hasattr(self.allocator, "reset"):
            self.allocator.reset()
        if self.current_observer is not None:
            self.current_observer.reset()
        self._initial_s = None if s is None else as_finite_float("s", s)
        if state is not None:
            self.follower.reset(as_finite_array("state", state, (6,)), self._initial_s)
        else:  # the follower starts afresh at the first step, from that step's state
            self.follower.s = None

    def set_memory(self, s: float, previous_command: ArrayLike) -> None:
        """Put the controller's memory where the caller keeps it.

        For a loop that carries these two states itself, as the python-control I/O system does
        (:func:`varact.interop.controller_iosystem`). Unlike :meth:`reset`, the law, the
        selector's state and the solver's warm start are kept.

        Parameters
        ----------
        s
            The virtual target's arc length [m].
        previous_command
            The thrust commanded at the last step [N] (n,), from which rate limits count.
        """
        self.follower.s = as_finite_float("s", s)
        self._previous = as_finite_array("previous_command", previous_command, (self.n,)).copy()

    @property
    def s(self) -> float | None:
        """The virtual target's arc length [m] (None before the first step)."""
        return self.follower.s

    @property
    def previous_command(self) -> Array:
        """The last commanded thrust [N] (a copy)."""
        return self._previous.copy()

    # ------------------------------------------------------------------ step
    def _check_efficiency(self, efficiency: ArrayLike | None) -> tuple[Array, bytes]:
        """``d`` and its key (its bytes); a ``d`` equal to the last one is not checked again."""
        if efficiency is None:
            efficiency = self._ones
        if type(efficiency) is np.ndarray and efficiency.dtype is _FLOAT \
                and efficiency.shape == (self.n,):
            key = efficiency.tobytes()
            if key == self._d_key:
                return efficiency, key
        d = as_finite_array("efficiency_estimate", efficiency, (self.n,))
        if _smallest(d) < 0.0 or _largest(d) > 1.0:  # finite: the plain reductions
            index = int(np.flatnonzero((d < 0) | (d > 1))[0])
            raise ValidationError(f"efficiency_estimate[{index}]", "a number in [0, 1]",
                                  float(d[index]))
        return d, d.tobytes()

    def _actuation(self, d: Array, key: bytes) -> Array:
        """``A = A' diag(d)``, recomputed only when ``d`` changes."""
        if key != self._d_key:
            self._A = self.geometry * d
            self._A.setflags(write=False)
            self._d_key = key
        return self._A  # type: ignore[return-value]

    def step(self, t: float, state: ArrayLike,
             efficiency_estimate: ArrayLike | None = None) -> ControlOutput:
        """One control step at time ``t`` [s] and state ``state``.

        Parameters
        ----------
        t
            Time [s].
        state
            ``[x, y, theta_m, u, v, r]`` [m, m, rad, m/s, m/s, rad/s].
        efficiency_estimate
            What the controller believes the thruster efficiencies ``d`` are (n,), in [0, 1];
            default all 1.

        Returns
        -------
        ControlOutput
            The forces to hold until the next step, and what produced them.
        """
        started = perf_counter()
        if not (type(t) is float and math.isfinite(t)):
            t = as_finite_float("t", t)
        if type(state) is np.ndarray and state.dtype is _FLOAT and state.shape == (6,):
            floats = state.tolist()
            if not math.isfinite(sum(floats)):
                state, floats = _checked_state(state)
        else:
            state, floats = _checked_state(state)
        if self.current_observer is not None:  # the last command, with the A it was made for
            self.current_observer.update(t, state, self._previous, self._A)
        d = efficiency_estimate
        if d is None or type(d) is not np.ndarray or d.dtype is not _FLOAT \
                or (key := d.tobytes()) != self._d_key or d.shape != self._shape:
            d, key = self._check_efficiency(d)
            A = self._actuation(d, key)
        else:  # the same d as last step: the same A
            A = self._A
        follower = self.follower
        if follower.s is None:
            follower.reset(state, self._initial_s)
        try:
            stack = follower._step_tasks(t, state, floats, A, self.lower, self.upper,
                                         self._reuse)
        except GuidanceError as error:
            return self._guidance_failed(started, str(error))
        guided = perf_counter()
        mode = follower.mode
        changed = mode != self._mode
        self._mode = mode
        problem = result = None
        fallback = False
        message = ""
        tasks = stack.tasks
        if tasks:
            if self._bias_terms:  # the model's float twin of bias(state) (the plant's rule)
                bias = np.array(self.dynamics.bias_terms(floats[3], floats[4], floats[5]))
            else:
                bias = self.dynamics.bias(state)
            workspace = None
            answer = None
            try:
                if self._reuse:
                    workspace = self._workspace
                    if workspace is not None and workspace.fits(tasks) \
                            and (workspace.key == self._d_key
                                 or workspace.rebase(self.builder, A, d)):
                        answer = workspace.allocate(tasks, bias, self._previous)
                        if answer is None or len(answer) != 2:
                            problem = workspace.refill(tasks, bias, self._previous)
                    else:
                        workspace = self._workspace = ProblemWorkspace(
                            self.builder, tasks, bias, A, self._previous, d, self.allocator)
                        problem = workspace.problem
                else:
                    problem = self.builder.build(stack, bias, A, self._previous, d)
            except GuidanceError as error:
                self._workspace = None
                return self._guidance_failed(started, str(error))
            if answer is not None and len(answer) == 2:  # the fused step took it
                command, residual = answer
                status = Status.OPTIMAL
                values = _fused_task_values(tasks, workspace, residual)
            else:
                if answer is None:
                    result = self.allocator.allocate(problem)
                else:  # the fused step's solver answer, judged by the general path
                    result = self.allocator._allocate_answered(problem, answer)
                command, status = result.forces, result.status
                fallback = status == Status.FALLBACK
                if fallback:
                    message = (f"allocator fell back ({result.fallback}): "
                               + "; ".join(result.notes))
                if workspace is None:
                    values = _task_values(tasks, problem.tasks, command)
                else:
                    values = _stacked_task_values(tasks, workspace, command)
        else:  # nothing can be followed: ramp the thrusters down within their rate limits
            command = self._ramp_down()
            status = NO_TASK
            values = TaskValues()
        allocated = perf_counter()
        finished = stack.finished
        reached = False
        if not finished:
            s_dot = stack.errors.s_dot
            if not math.isfinite(s_dot):
                raise ValidationError("s_dot", "a finite number", s_dot)
            reached = follower._advance(self.dt, s_dot)
        self._previous = command
        records = self.records
        ended = perf_counter()
        return ControlOutput(
            command, mode, changed, follower.last_reason, status, fallback, stack.errors,
            stack.info, values, finished, reached,
            StepTimings(guided - started, allocated - guided, ended - started), message,
            problem if records else None, result if records else None,
            stack if records else None)

    def _ramp_down(self) -> Array:
        previous = self._previous
        return np.clip(np.zeros(self.n), previous - self._ramp, previous + self._ramp)

    def _guidance_failed(self, started: float, message: str) -> ControlOutput:
        command = self._ramp_down()
        self._previous = command
        changed = self._mode != "none"
        self._mode = "none"
        elapsed = perf_counter() - started
        return ControlOutput(command, "none", changed, message, GUIDANCE_FAILED, False, None,
                             {}, TaskValues(), False, False, StepTimings(elapsed, 0.0, elapsed),
                             message)

    def to_iosystem(self, name: str = "controller"):
        """Return this controller as a discrete-time ``control.nlsys`` at its control rate.

        Inputs the state and the efficiency estimate, states the target arc length and the
        previous command, outputs the forces: see :func:`varact.interop.controller_iosystem`.
        """
        from varact.interop.controller import controller_iosystem

        return controller_iosystem(self, name)

    def __getstate__(self) -> dict[str, Any]:
        state = self.__dict__.copy()
        state["_workspace"] = None  # its arrays are views of each other: rebuilt at next step
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__dict__.update(state)

    def __repr__(self) -> str:
        return (f"Controller({self.n} thrusters, allocator={self.allocator_name!r}, "
                f"{self.control_rate:g} Hz, s={self.s})")


def _checked_state(state: ArrayLike) -> tuple[Array, list[float]]:
    """The state as a finite float array (6,) and as six floats (ValidationError if not)."""
    if type(state) is np.ndarray and state.dtype is _FLOAT and state.shape == (6,):
        values = state.tolist()
        if math.isfinite(sum(values)):
            return state, values
    state = as_finite_array("state", state, (6,))
    return state, state.tolist()


def _stacked_task_values(guidance_tasks, workspace: ProblemWorkspace,
                         command: Array) -> TaskValues:
    """:func:`_task_values` from the workspace's stacked arrays (three array operations)."""
    problem = workspace.problem
    residual = _dot(problem.G, command)
    residual -= problem.target
    if workspace.order is not None:
        residual = residual[workspace.order]
    return TaskValues._of_targets(workspace.names, workspace.priorities,
                                  workspace.guidance_rows,
                                  tuple([task.target for task in guidance_tasks]), residual)


def _fused_task_values(guidance_tasks, workspace: ProblemWorkspace,
                       residual: Array) -> TaskValues:
    """:func:`_stacked_task_values` from the fused step's residual (priority order)."""
    if workspace.order is not None:
        residual = residual[workspace.order]
    return TaskValues._of_targets(workspace.names, workspace.priorities,
                                  workspace.guidance_rows,
                                  tuple([task.target for task in guidance_tasks]), residual)


def _task_values(guidance_tasks, allocation_tasks, command: Array) -> TaskValues:
    """Targets and residuals of the guidance tasks for the commanded forces.

    The residual of a task is ``G f - t`` with ``G`` and ``t`` the task on the forces; its
    achieved value is the guidance target plus that residual.
    """
    names = []
    priorities = []
    rows = []
    targets = []
    residuals = []
    start = 0
    for task, alloc_task in zip(guidance_tasks, allocation_tasks, strict=True):
        target = task.target
        names.append(task.name)
        priorities.append(int(task.priority))
        rows.append(slice(start, start + target.size))
        start += target.size
        targets.append(target)
        residuals.append(alloc_task.G @ command - alloc_task.target)
    return TaskValues(tuple(names), tuple(priorities), tuple(rows), np.concatenate(targets),
                      np.concatenate(residuals))
