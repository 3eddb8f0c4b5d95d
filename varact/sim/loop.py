"""The closed loop: controller -> actuators -> plant -> recorder, at a fixed control rate.

Each control step (period ``dt = 1 / control_rate``) the :class:`~varact.control.Controller`
reads the state and the efficiencies it *believes* (the true ones, or an estimate), evaluates
the guidance (the law the current actuation allows), builds the allocation problem from the
plant's ``M``, bias and ``A``, allocates, and the command is held (zero-order hold). The
actuator model (saturation, dead zone, rate limit) turns the command into thrust, and the plant
integrates with the *true* efficiencies over the step (RK4 by default, ``substeps`` finer steps
if asked). The virtual target's arc length ``s`` is a controller state, advanced once per step.
:func:`simulate` is only this loop and the recorder; everything a control step does is in the
controller, which a user's own loop can call the same way.

The loop's own work is small next to the controller's: the actuator model and the integration
run on Python floats (:meth:`~varact.plant.ActuatorModel.thrust`,
:class:`~varact.plant.stepper.PlantStepper`), the efficiencies of piecewise-constant schedules
are evaluated once per interval between events, and the recorder writes rows of preallocated
arrays; the DataFrame is built once, at the end.
"""

from __future__ import annotations

import inspect
import math
import sys
from collections.abc import Callable, Mapping, Sequence
from dataclasses import replace
from typing import Any

import numpy as np
import pandas as pd
from numpy.typing import ArrayLike, NDArray

from varact._validation import as_finite_array, check_positive
from varact.allocation import Allocator
from varact.control import Controller, ControlOutput, TaskValues
from varact.errors import ValidationError
from varact.guidance import wrap_angle
from varact.plant import Vehicle, VehicleEfficiency, check_efficiency
from varact.plant.dynamics import Dynamics
from varact.plant.integrators import INTEGRATORS
from varact.plant.stepper import PlantStepper
from varact.sim import columns as col
from varact.sim.budget import check_run_budget
from varact.sim.metrics import ActuatorLimits, MetricOptions, compute_metrics
from varact.sim.result import SimEvent, SimulationResult

__all__ = ["simulate"]

EfficiencyLike = VehicleEfficiency | Mapping | Sequence | Callable | None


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
    controller_model: Dynamics | None = None,
    controller_options: Mapping[str, Any] | None = None,
    current_observer: Any = None,
) -> SimulationResult:
    """Simulate path following in closed loop.

    Every step the controller is handed ``vehicle.measured_state(t, state)`` (the state plus
    the vehicle's ``state_noise``, if any; the state itself otherwise), and the plant
    integrates the true state. The recorded state columns are the true state; the path errors
    (``y1``, ...) are those the controller computed from the measured state.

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
    controller_model
        The dynamics the controller believes (its ``M`` and ``bias``, e.g. a still-water
        model in a current, or a :class:`~varact.plant.KnownCurrentModel`); default the
        plant's ``vehicle.dynamics``. A ``law`` given as a name builds its follower on it.
    controller_options
        Further keyword arguments of the :class:`~varact.control.Controller`.
    current_observer
        Optional :class:`~varact.control.CurrentObserver` handed to the controller (an
        unknown constant current estimated on line; see ``docs/currents.md``).

    Returns
    -------
    SimulationResult
        When guidance cannot produce finite tasks (a non-finite target, a speed reference that
        is not positive), the run ends at that step with a ``"diverged"`` event saying why.
    """
    if not isinstance(vehicle, Vehicle):
        raise ValidationError("vehicle", "a varact.plant.Vehicle", vehicle)
    if efficiency is not None:
        vehicle = vehicle.with_efficiency(efficiency)
    estimate = _estimate_function(estimated_efficiency, vehicle)
    duration = check_positive("duration", duration)
    control_rate = check_positive("control_rate", control_rate)
    dt = 1.0 / control_rate
    if method != "adaptive" and method not in INTEGRATORS:
        raise ValidationError("method", f"one of {sorted(INTEGRATORS) + ['adaptive']}", method)
    substeps = 1
    if integration_step is not None:
        h = check_positive("integration_step", integration_step)
        substeps = round(dt / h)
        if substeps < 1 or abs(substeps * h - dt) > 1e-9 * dt:
            raise ValidationError("integration_step",
                                  f"a divisor of the control period {dt:g} s", h)
    state = vehicle.check_state(initial_state, "initial_state")
    check_run_budget(duration, control_rate, substeps, vehicle.n_thrusters, initial_position=state)
    steps = _step_count(duration, dt)
    believed = vehicle if controller_model is None else Vehicle(
        vehicle.thrusters, _checked_model(controller_model), name=vehicle.name)
    _check_controller_options(controller_options)
    keywords = dict(controller_options or {})
    if current_observer is not None:
        if keywords.get("current_observer") is not None:
            raise ValidationError("current_observer", "one observer, given either as "
                                  "current_observer= or in controller_options", current_observer)
        keywords["current_observer"] = current_observer
    controller = Controller(believed, path, allocator, law=law,
                            allocator_options=allocator_options, control_rate=control_rate,
                            effort=effort, effort_linear=effort_linear, **keywords)
    controller.reset(vehicle.measured_state(0.0, state), None if initial_s is None else float(
        as_finite_array("initial_s", initial_s, ())))
    options = metric_options or MetricOptions()
    return _run(controller, vehicle, state, estimate, steps, dt, method, substeps, options,
                duration, _progress(steps, progress), label)


def _checked_model(model: Any) -> Dynamics:
    if not isinstance(model, Dynamics):
        raise ValidationError("controller_model", "a varact.plant.dynamics.Dynamics model "
                              "(or None: the plant's)", model)
    return model


def _check_controller_options(options: Mapping[str, Any] | None) -> None:
    if options is None:
        return
    if not isinstance(options, Mapping):
        raise ValidationError("controller_options", "a mapping of Controller keywords", options)
    known = set(inspect.signature(Controller).parameters) - {"vehicle", "guidance",
                                                            "allocator", "law",
                                                            "allocator_options",
                                                            "control_rate", "effort",
                                                            "effort_linear"}
    for key in options:
        if key not in known:
            raise ValidationError("controller_options", "keywords of varact.control.Controller "
                                  "that simulate does not set itself: " + ", ".join(
                                      sorted(known)), key)


def _step_count(duration: float, dt: float) -> int:
    """The number of control steps of a run.

    Refuses a control period longer than the run, and a run whose whole number of periods
    would miss the asked duration by more than 1 % (e.g. 0.02 Hz over 60 s: one 50 s step).
    """
    if dt > duration * (1.0 + 1e-9):
        raise ValidationError(
            "control_rate", f"at least 1 / duration = {1.0 / duration:g} Hz (one control step "
            f"of {dt:g} s would overrun the {duration:g} s run)", 1.0 / dt,
            "Raise the control rate or lengthen the run.")
    steps = max(1, round(duration / dt))
    if abs(steps * dt - duration) > 0.01 * duration:
        raise ValidationError(
            "duration", f"a whole number of control periods of {dt:g} s (within 1 %): "
            f"{steps} periods simulate {steps * dt:g} s", duration,
            "Choose a duration that is a multiple of 1 / control_rate.")
    return steps


def _run(controller: Controller, vehicle: Vehicle, state: NDArray[np.float64], estimate,
         steps: int, dt: float, method: str, substeps: int, options: MetricOptions,
         duration: float, bar, label: str) -> SimulationResult:
    """The loop: controller step, actuator, integrator, recorder; then the metrics."""
    events: list[SimEvent] = [
        SimEvent(e.time, "fault", e.description,
                 {"thruster": e.thruster, "type": e.kind, "value": e.value})
        for e in vehicle.efficiency.events(vehicle.thruster_names) if 0.0 <= e.time <= duration
    ]
    recorder = _Recorder(steps, vehicle)
    previous_thrust = np.zeros(vehicle.n_thrusters)
    efficiency = vehicle.efficiency.shared_value
    actuate = vehicle.actuator.thrust
    plant = PlantStepper(vehicle, method, substeps)
    bound = options.divergence_bound
    # the controller sees the measured state (state noise), the plant integrates the true one
    measure = vehicle.measured_state if vehicle.state_noise is not None else None
    end_reported = False
    in_fallback = False
    stop_reason = ""
    for k in range(steps):
        t = k * dt
        d_true = efficiency(t, state)  # read-only, shared between the steps of an interval
        seen = state if measure is None else measure(t, state)
        # the controller gets its own copy of d (it may keep it)
        d_est = d_true.copy() if estimate is None else estimate(t, seen)
        out = controller.step(t, seen, d_est)
        if out.law_changed and out.errors is not None:
            mode = out.law
            kind = "cannot-follow" if mode == "none" else (
                "law-switch" if k else "law-initial")
            events.append(SimEvent(t, kind, out.reason or f"law {mode}",
                                   {"from": recorder.modes[-1] if k else "", "to": mode}))
        if out.fallback and not in_fallback:
            events.append(SimEvent(t, "fallback", out.message, {"status": out.status}))
        in_fallback = out.fallback
        thrust = actuate(out.forces, previous_thrust, dt)
        recorder.record(k, state, out, thrust, d_true, d_est)
        if out.errors is None:  # guidance could not produce finite tasks: the run diverged
            events.append(SimEvent(t, "diverged", f"guidance failed: {out.message}",
                                   {"status": out.status}))
            stop_reason = "diverged"
            break
        if out.finished:
            events.append(SimEvent(t, "path-end", "the target reached the end of the path; "
                                   "the run stops", {}))
            stop_reason = "path-end"
            break
        state = plant.step(t, state, thrust, dt)  # over the control period, thrust held
        previous_thrust = thrust
        if out.reached_end and controller.follower.target.end == "hold" and not end_reported:
            events.append(SimEvent(t + dt, "path-end", "the target reached the end of the "
                                   "path and holds there", {}))
            end_reported = True
        if bar is not None:
            bar.update(1)
        y1 = out.errors.y1
        finite = math.isfinite(sum(state.tolist())) or bool(np.isfinite(state).all())
        if not finite or abs(y1) > bound:
            events.append(SimEvent(t + dt, "diverged", "non-finite state" if not finite else
                                   f"|y1| = {abs(y1):.3g} m > {bound:g} m", {}))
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
    return SimulationResult(frame, events, metrics, vehicle, controller.follower.target.path,
                            controller.allocator_name, dt, recorder.priorities, label)


class _TaskLayout:
    """The stacked task rows of one task structure (names, rows) over the steps that had it."""

    __slots__ = ("names", "priorities", "residuals", "rows", "targets")

    def __init__(self, steps: int, tasks: TaskValues):
        self.names = tasks.names
        self.priorities = tasks.priorities
        self.rows = tasks.rows
        size = tasks.target.size
        self.targets = np.full((steps, size), np.nan)
        self.residuals = np.full((steps, size), np.nan)


class _Recorder:
    """The time series of a run, filled one control step at a time (preallocated arrays).

    A step stores rows (state, path errors, forces, stacked task targets and residuals); what
    derives from them (saturation flags, achieved task values, residual norms) is computed on
    the whole run in :meth:`frame`.
    """

    _ERRORS = ("nu", "beta", "s", "s1", "y1", "psi")

    def __init__(self, steps: int, vehicle: Vehicle):
        self.steps = steps
        self.n = vehicle.n_thrusters
        self.states = np.full((steps, 6), np.nan)
        self.errors = np.full((steps, len(self._ERRORS)), np.nan)
        self.delta = np.full(steps, np.nan)
        self.orientation_error = np.full(steps, np.nan)
        self.alloc_time = np.full(steps, np.nan)
        self.commands, self.thrusts, self.efficiencies, self.estimates = (
            np.full((steps, self.n), np.nan) for _ in range(4))
        self.fallback = np.zeros(steps, dtype=bool)
        self.modes: list[str] = []
        self.statuses: list[str] = []
        self.layouts: dict[tuple[str, ...], _TaskLayout] = {}
        self.priorities: dict[str, int] = {}
        self.count = 0
        self._lower, self._upper = vehicle.lower, vehicle.upper
        self._tolerance = 1e-9 * np.maximum(np.abs(vehicle.lower), np.abs(vehicle.upper))

    def record(self, k: int, state: NDArray[np.float64], out: ControlOutput,
               thrust: NDArray[np.float64], d_true: NDArray[np.float64],
               d_est: NDArray[np.float64]) -> None:
        """Store control step ``k`` (the controller's output and what the plant did)."""
        self.states[k] = state
        errors = out.errors
        if errors is not None:
            self.errors[k] = (errors.nu, errors.beta, errors.s, errors.s1, errors.y1,
                              errors.psi)
        info = out.info
        delta = info.get("delta")
        if delta is not None:
            self.delta[k] = delta
        theta_d = info.get("theta_d")
        if theta_d is not None:
            self.orientation_error[k] = wrap_angle(theta_d - state[2])
        self.alloc_time[k] = out.timings.allocation
        self.commands[k] = out.forces
        self.thrusts[k] = thrust
        self.efficiencies[k] = d_true
        self.estimates[k] = d_est
        self.fallback[k] = out.fallback
        self.modes.append(out.law)
        self.statuses.append(out.status)
        tasks = out.tasks
        if tasks.names:
            layout = self.layouts.get(tasks.names)
            if layout is None:
                layout = self.layouts[tasks.names] = _TaskLayout(self.steps, tasks)
                for name, priority in zip(tasks.names, tasks.priorities, strict=True):
                    self.priorities.setdefault(name, priority)
            layout.targets[k] = tasks.target
            layout.residuals[k] = tasks.residuals
        self.count = k + 1

    def _task_columns(self, count: int) -> dict[str, dict[str, NDArray[np.float64]]]:
        """Per task name: target and achieved (steps, rows) and the residual norm (steps,)."""
        columns: dict[str, dict[str, NDArray[np.float64]]] = {}
        for layout in self.layouts.values():
            used = ~np.isnan(layout.targets[:count, 0])
            for name, rows in zip(layout.names, layout.rows, strict=True):
                size = rows.stop - rows.start
                values = columns.get(name)
                if values is None:
                    values = columns[name] = {
                        "target": np.full((count, size), np.nan),
                        "achieved": np.full((count, size), np.nan),
                        "residual": np.full(count, np.nan)}
                target = layout.targets[:count, rows][used]
                residual = layout.residuals[:count, rows][used]
                width = min(size, values["target"].shape[1])
                values["target"][used, :width] = target[:, :width]
                values["achieved"][used, :width] = (target + residual)[:, :width]
                values["residual"][used] = np.sqrt((residual * residual).sum(axis=1))
        return {name: columns[name] for name in self.priorities}

    def frame(self, dt: float) -> pd.DataFrame:
        """The recorded steps as a DataFrame (columns of :mod:`varact.sim.columns`)."""
        count = self.count
        data: dict[str, Any] = {"t": np.arange(count) * dt}
        for i, name in enumerate(col.STATE_COLUMNS):
            data[name] = self.states[:count, i]
        for i, name in enumerate(self._ERRORS):
            data[name] = self.errors[:count, i]
        data["delta"] = self.delta[:count]
        data["orientation_error"] = self.orientation_error[:count]
        data["law"] = self.modes[:count]
        commands = self.commands[:count]
        saturated = ((commands >= self._upper - self._tolerance)
                     | (commands <= self._lower + self._tolerance))
        for i in range(self.n):
            data[col.command_column(i)] = commands[:, i]
            data[col.thrust_column(i)] = self.thrusts[:count, i]
            data[col.efficiency_column(i)] = self.efficiencies[:count, i]
            data[col.estimate_column(i)] = self.estimates[:count, i]
            data[col.saturated_column(i)] = saturated[:, i]
        for name, values in self._task_columns(count).items():
            for row in range(values["target"].shape[1]):
                data[col.target_column(name, row)] = values["target"][:, row]
                data[col.achieved_column(name, row)] = values["achieved"][:, row]
            data[col.residual_column(name)] = values["residual"]
        data["alloc_status"] = self.statuses[:count]
        data["alloc_time"] = self.alloc_time[:count]
        data["alloc_fallback"] = self.fallback[:count]
        return pd.DataFrame(data)
