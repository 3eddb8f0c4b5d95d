"""The closed loop: guidance -> allocation -> actuators -> plant, at a fixed control rate.

Each control step (period ``dt = 1 / control_rate``) the controller reads the state, evaluates
the guidance (the law the current actuation allows), builds the allocation problem from the
plant's ``M``, bias and ``A`` with the efficiencies it *believes* (the true ones, or an
estimate), allocates, and holds the command (zero-order hold). The actuator model (saturation,
dead zone, rate limit) turns the command into thrust, and the plant integrates with the *true*
efficiencies over the step (RK4 by default, ``substeps`` finer steps if asked). The virtual
target's arc length ``s`` is a controller state, advanced once per step.
"""

from __future__ import annotations

import math
import sys
import time as _time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import replace
from typing import Any

import numpy as np
import pandas as pd
from numpy.typing import ArrayLike, NDArray

from varact import allocation as _allocation
from varact._validation import as_finite_array, check_positive
from varact.allocation import Allocator, ProblemBuilder, Status
from varact.errors import ValidationError
from varact.guidance import LawC, LawCPrime, PathFollower, wrap_angle
from varact.plant import Vehicle, VehicleEfficiency, check_efficiency
from varact.plant.integrators import integrate
from varact.sim import columns as col
from varact.sim.metrics import ActuatorLimits, MetricOptions, compute_metrics
from varact.sim.result import SimEvent, SimulationResult

__all__ = ["simulate"]

EfficiencyLike = VehicleEfficiency | Mapping | Sequence | Callable | None


def _as_follower(law: Any, path: Any, vehicle: Vehicle) -> PathFollower:
    if isinstance(law, PathFollower):
        return law
    if isinstance(law, (LawC, LawCPrime)):
        return PathFollower.with_law(law, vehicle.dynamics)
    if isinstance(law, str):
        if path is None:
            raise ValidationError("path", "a path when the law is given by name", None)
        return PathFollower(path, vehicle.dynamics, law=law)
    raise ValidationError("law", "'auto', 'C', \"C'\", a PathFollower, LawC or LawCPrime", law)


def _as_allocator(allocator: Any, options: Mapping[str, Any] | None) -> Allocator:
    if isinstance(allocator, str):
        return _allocation.get(allocator, **dict(options or {}))
    if options:
        raise ValidationError("allocator_options", "no options with an allocator object",
                              options)
    if not isinstance(allocator, Allocator):
        raise ValidationError("allocator", "a registered name or a varact Allocator", allocator)
    return allocator


def _estimate_function(estimate: EfficiencyLike, vehicle: Vehicle):
    if estimate is None:
        return None
    if isinstance(estimate, VehicleEfficiency):
        schedule = estimate
    elif callable(estimate) and not isinstance(estimate, (Mapping, Sequence)):
        def checked(t: float, state: NDArray[np.float64]) -> NDArray[np.float64]:
            return check_efficiency(estimate(t, state), vehicle.n_thrusters,
                                    "estimated_efficiency")
        return checked
    else:
        schedule = VehicleEfficiency(vehicle.n_thrusters, estimate)
    if schedule.n != vehicle.n_thrusters:
        raise ValidationError("estimated_efficiency", f"{vehicle.n_thrusters} thrusters",
                              schedule.n)
    return schedule


def _check_dead_zones_reachable(vehicle: Vehicle, dt: float) -> None:
    """Refuse a thruster whose dead zone cannot be crossed from 0 within one control step.

    From zero thrust, a command must reach ``dead_zone`` in one step to produce anything; with
    ``rate_limit * dt < dead_zone`` no admissible command does, and the thruster stays off for
    the whole run without any allocator being at fault.
    """
    reach = vehicle.rate_limits * dt
    blocked = (vehicle.dead_zones > 0) & (reach < vehicle.dead_zones)
    if blocked.any():
        i = int(np.flatnonzero(blocked)[0])
        raise ValidationError(
            f"thrusters[{i}] ({vehicle.thruster_names[i]}).dead_zone",
            f"a dead zone <= rate_limit * dt = {reach[i]:g} N (the most a command can change "
            f"in one control step of {dt:g} s)", float(vehicle.dead_zones[i]),
            "Raise the rate limit or lower the control rate, or the thruster can never start.")


def _progress(total: int, enabled: bool | None):
    if enabled is None:
        enabled = sys.stderr.isatty() and "pytest" not in sys.modules
    if not enabled:
        return None
    try:
        from tqdm import tqdm
    except ImportError:  # pragma: no cover - tqdm is a dependency
        return None
    return tqdm(total=total, unit="step", leave=False, desc="varact")


def simulate(
    vehicle: Vehicle,
    path: Any,
    law: Any = "auto",
    allocator: str | Allocator = "qp",
    efficiency: EfficiencyLike = None,
    initial_state: ArrayLike = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0),
    duration: float = 60.0,
    control_rate: float = 100.0,
    integration_step: float | None = None,
    *,
    method: str = "rk4",
    initial_s: float | None = None,
    estimated_efficiency: EfficiencyLike = None,
    allocator_options: Mapping[str, Any] | None = None,
    effort: str = "efficiency",
    effort_linear: float = 0.0,
    metric_options: MetricOptions | None = None,
    progress: bool | None = None,
    label: str = "",
) -> SimulationResult:
    """Simulate path following in closed loop.

    Parameters
    ----------
    vehicle
        The plant (thrusters, dynamics, efficiency schedule).
    path
        The path to follow (a :class:`~varact.guidance.paths.Path`), or ``None`` when ``law``
        already carries its virtual target.
    law
        ``"auto"`` (the law selector picks C or C' from the actuation at every step), ``"C"``
        or ``"C'"`` (forced), a :class:`~varact.guidance.PathFollower` (gains, orientation
        target, selector), or a ready :class:`~varact.guidance.LawC` /
        :class:`~varact.guidance.LawCPrime`.
    allocator
        A registered allocator name (``"qp"``, ``"hqp"``, ``"pinv-zeta"``, ...) or an object.
    efficiency
        The true efficiency schedule; default: the vehicle's own.
    initial_state
        ``[x, y, theta_m, u, v, r]`` at t = 0.
    duration
        Simulated time [s].
    control_rate
        Control frequency [Hz] (zero-order hold between steps).
    integration_step
        Plant integration step [s]; default one step per control period. It must divide the
        control period into a whole number of steps.
    method
        ``"rk4"``, ``"rk2"`` or ``"adaptive"``.
    initial_s
        Virtual-target arc length at t = 0 [m]; default the projection of the start point.
    estimated_efficiency
        What the controller believes d is (schedule, mapping or callable ``(t, state) -> d``);
        default the true efficiencies.
    allocator_options
        Options for a named allocator (e.g. ``{"solver": "quadprog"}``).
    effort, effort_linear
        Effort of the allocation problem (see :func:`varact.allocation.problem_from_tasks`).
    metric_options
        Thresholds of the metrics.
    progress
        Show a progress bar (default: only on an interactive terminal, never under pytest).
    label
        Free label stored in the result.

    Returns
    -------
    SimulationResult
    """
    if not isinstance(vehicle, Vehicle):
        raise ValidationError("vehicle", "a varact.plant.Vehicle", vehicle)
    if efficiency is not None:
        vehicle = vehicle.with_efficiency(efficiency)
    follower = _as_follower(law, path, vehicle)
    target = follower.target
    allocator_object = _as_allocator(allocator, allocator_options)
    estimate = _estimate_function(estimated_efficiency, vehicle)
    duration = check_positive("duration", duration)
    control_rate = check_positive("control_rate", control_rate)
    dt = 1.0 / control_rate
    substeps = 1
    if integration_step is not None:
        h = check_positive("integration_step", integration_step)
        substeps = round(dt / h)
        if substeps < 1 or abs(substeps * h - dt) > 1e-9 * dt:
            raise ValidationError("integration_step",
                                  f"a divisor of the control period {dt:g} s", h)
    _check_dead_zones_reachable(vehicle, dt)
    state = vehicle.check_state(initial_state, "initial_state")
    follower.reset(state, None if initial_s is None else float(
        as_finite_array("initial_s", initial_s, ())))
    options = metric_options or MetricOptions()
    steps = max(1, round(duration / dt))
    n = vehicle.n_thrusters
    if hasattr(allocator_object, "reset"):
        allocator_object.reset()

    events: list[SimEvent] = [
        SimEvent(e.time, "fault", e.description,
                 {"thruster": e.thruster, "type": e.kind, "value": e.value})
        for e in vehicle.efficiency.events(vehicle.thruster_names) if 0.0 <= e.time <= duration
    ]
    recorder = _Recorder(steps, vehicle)
    lower, upper = vehicle.lower, vehicle.upper
    bias = vehicle.dynamics.bias
    geometry = vehicle.geometry
    previous_command = np.zeros(n)
    previous_thrust = np.zeros(n)
    rate_limits = vehicle.rate_limits if np.isfinite(vehicle.rate_limits).any() else None
    builder = ProblemBuilder(lower, upper, M_inv=vehicle.dynamics.M_inv,
                             dead_zones=vehicle.dead_zones, rate_limits=rate_limits,
                             dt=dt if rate_limits is not None else None, effort=effort,
                             effort_linear=effort_linear)
    last_mode = None
    in_fallback = False
    end_reported = False
    bar = _progress(steps, progress)
    stop_reason = ""
    for k in range(steps):
        t = k * dt
        d_true = vehicle.efficiency(t, state)
        d_est = d_true if estimate is None else estimate(t, state)
        A = geometry * d_est
        stack = follower.tasks(t, state, A, lower, upper)
        mode = follower.mode
        if mode != last_mode:
            kind = "cannot-follow" if mode == "none" else (
                "law-switch" if last_mode is not None else "law-initial")
            events.append(SimEvent(t, kind, follower.last_reason or f"law {mode}",
                                   {"from": last_mode or "", "to": mode}))
            last_mode = mode
        started = _time.perf_counter()
        if len(stack):
            problem = builder.build(stack, bias(state), A, previous_command, d_est)
            result = allocator_object.allocate(problem)
            command, status = result.forces, result.status
            failed = status == Status.FALLBACK
            if failed and not in_fallback:
                events.append(SimEvent(t, "fallback", f"allocator fell back "
                                       f"({result.fallback}): " + "; ".join(result.notes),
                                       {"status": status}))
        else:  # nothing can be followed: ramp the thrusters down within their rate limits
            problem = None
            step = vehicle.rate_limits * dt
            command = np.clip(np.zeros(n), previous_command - step, previous_command + step)
            status, failed = "no-task", False
        alloc_time = _time.perf_counter() - started
        in_fallback = failed
        actuated = vehicle.actuator.apply_checked(command, previous_thrust, dt, d_true)
        recorder.record(k, state, stack, problem, command, actuated.thrust, d_true, d_est,
                        mode, status, failed, alloc_time)
        if stack.finished:
            events.append(SimEvent(t, "path-end", "the target reached the end of the path; "
                                   "the run stops", {}))
            stop_reason = "path-end"
            break
        # plant over the control period, command held
        thrust = actuated.thrust
        state_before = state
        state = integrate(lambda time, x, held=thrust: vehicle.derivative(time, x, held), t,
                          state, dt, method=method, substeps=substeps)
        previous_command = command
        previous_thrust = thrust
        if follower.advance(state_before, dt, stack.errors.s_dot) and target.end == "hold" \
                and not end_reported:
            events.append(SimEvent(t + dt, "path-end", "the target reached the end of the "
                                   "path and holds there", {}))
            end_reported = True
        if bar is not None:
            bar.update(1)
        finite = bool(np.isfinite(state).all())
        if not finite or abs(stack.errors.y1) > options.divergence_bound:
            events.append(SimEvent(t + dt, "diverged", "non-finite state" if not finite else
                                   f"|y1| = {abs(stack.errors.y1):.3g} m > "
                                   f"{options.divergence_bound:g} m", {}))
            stop_reason = "diverged"
            break
    if bar is not None:
        bar.close()
    frame = recorder.frame(dt)
    events.sort(key=lambda event: event.time)
    limits = ActuatorLimits(vehicle.lower, vehicle.upper, vehicle.dead_zones,
                            vehicle.rate_limits)
    metrics = compute_metrics(frame, limits, dt,
                              [e.time for e in events if e.kind == "fault"],
                              replace(options, task_priorities=recorder.priorities))
    if stop_reason == "diverged":
        metrics["diverged"] = True
    metrics["stopped"] = stop_reason or None
    modes = recorder.modes
    metrics["law_switches"] = sum(1 for a, b in zip(modes, modes[1:], strict=False) if a != b)
    priorities = recorder.priorities
    return SimulationResult(frame, events, metrics, vehicle, target.path,
                            getattr(allocator_object, "name", str(allocator)), dt, priorities,
                            label)


class _Recorder:
    """The time series of a run, filled one control step at a time (preallocated arrays)."""

    def __init__(self, steps: int, vehicle: Vehicle):
        self.steps = steps
        self.n = vehicle.n_thrusters
        self.scalars = {name: np.full(steps, np.nan) for name in
                        (*col.STATE_COLUMNS, *col.PATH_COLUMNS, "orientation_error",
                         "alloc_time")}
        self.per_thruster = {kind: np.full((steps, self.n), np.nan) for kind in
                             ("command", "thrust", "efficiency", "estimate")}
        self.saturated = np.zeros((steps, self.n), dtype=bool)
        self.fallback = np.zeros(steps, dtype=bool)
        self.modes: list[str] = []
        self.statuses: list[str] = []
        self.tasks: dict[str, dict[str, NDArray[np.float64]]] = {}
        self.priorities: dict[str, int] = {}
        self.count = 0
        self._lower, self._upper = vehicle.lower, vehicle.upper
        self._tolerance = 1e-9 * np.maximum(np.abs(vehicle.lower), np.abs(vehicle.upper))

    def record(self, k: int, state, stack, problem, command, thrust, d_true, d_est, mode: str,
               status: str, failed: bool, alloc_time: float) -> None:
        """Store control step ``k``."""
        scalars = self.scalars
        for name, value in zip(col.STATE_COLUMNS, state, strict=True):
            scalars[name][k] = value
        errors = stack.errors
        for name in ("nu", "beta", "s", "s1", "y1", "psi"):
            scalars[name][k] = getattr(errors, name)
        scalars["delta"][k] = stack.info.get("delta", np.nan)
        theta_d = stack.info.get("theta_d")
        if theta_d is not None:
            scalars["orientation_error"][k] = wrap_angle(theta_d - state[2])
        scalars["alloc_time"][k] = alloc_time
        self.per_thruster["command"][k] = command
        self.per_thruster["thrust"][k] = thrust
        self.per_thruster["efficiency"][k] = d_true
        self.per_thruster["estimate"][k] = d_est
        self.saturated[k] = ((command >= self._upper - self._tolerance)
                             | (command <= self._lower + self._tolerance))
        self.fallback[k] = failed
        self.modes.append(mode)
        self.statuses.append(status)
        for task, alloc_task in zip(stack.tasks, problem.tasks if problem else (), strict=True):
            values = self.tasks.get(task.name)
            if values is None:
                rows = task.target.size
                values = self.tasks[task.name] = {
                    "target": np.full((self.steps, rows), np.nan),
                    "achieved": np.full((self.steps, rows), np.nan),
                    "residual": np.full(self.steps, np.nan)}
                self.priorities[task.name] = int(task.priority)
            allocated = alloc_task.G @ command
            residual = allocated - alloc_task.target
            values["target"][k] = task.target
            values["achieved"][k] = task.target + residual  # S nu_dot of the commanded forces
            values["residual"][k] = math.sqrt(float(residual @ residual))
        self.count = k + 1

    def frame(self, dt: float) -> pd.DataFrame:
        """The recorded steps as a DataFrame (columns of :mod:`varact.sim.columns`)."""
        count = self.count
        data: dict[str, Any] = {"t": np.arange(count) * dt}
        for name, values in self.scalars.items():
            if name != "alloc_time":
                data[name] = values[:count]
        data["law"] = self.modes[:count]
        for i in range(self.n):
            data[col.command_column(i)] = self.per_thruster["command"][:count, i]
            data[col.thrust_column(i)] = self.per_thruster["thrust"][:count, i]
            data[col.efficiency_column(i)] = self.per_thruster["efficiency"][:count, i]
            data[col.estimate_column(i)] = self.per_thruster["estimate"][:count, i]
            data[col.saturated_column(i)] = self.saturated[:count, i]
        for name, values in self.tasks.items():
            for row in range(values["target"].shape[1]):
                data[col.target_column(name, row)] = values["target"][:count, row]
                data[col.achieved_column(name, row)] = values["achieved"][:count, row]
            data[col.residual_column(name)] = values["residual"][:count]
        data["alloc_status"] = self.statuses[:count]
        data["alloc_time"] = self.scalars["alloc_time"][:count]
        data["alloc_fallback"] = self.fallback[:count]
        return pd.DataFrame(data)
