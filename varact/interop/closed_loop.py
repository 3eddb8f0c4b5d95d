"""The closed loop built with :func:`control.interconnect`, and its response.

:func:`closed_loop` connects the sampled plant (:func:`varact.interop.sampled_plant`) and the
sampled controller (:func:`varact.interop.controller_iosystem`) by signal name: the plant's
outputs ``x .. r`` feed the controller, whose outputs (labelled by thruster name) are the
plant's inputs. The efficiency estimate ``d_<name>`` stays an external input.
:func:`closed_loop_response` runs :func:`control.input_output_response` on it from a start
state and returns the time response; with the same integrator, step and allocator it follows
:func:`varact.sim.simulate` step for step.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import control
import numpy as np
from numpy.typing import ArrayLike, NDArray

from varact._validation import check_positive
from varact.control import Controller
from varact.errors import ValidationError
from varact.interop.controller import (
    EFFICIENCY_INPUT_PREFIX,
    SteppedController,
    controller_iosystem,
    law_controller,
)
from varact.interop.plant import sampled_plant
from varact.plant.vehicle import STATE_NAMES, Vehicle

__all__ = ["ClosedLoop", "closed_loop", "closed_loop_response"]


@dataclass
class ClosedLoop:
    """A closed loop as python-control sees it.

    Attributes
    ----------
    system
        The interconnected discrete-time system: inputs ``d_<name>``; outputs ``x .. r``
        and the commands (thruster names); states the plant's then the controller's.
    plant, controller_system
        Its two parts.
    controller
        The :class:`SteppedController` behind ``controller_system``.
    """

    system: control.InterconnectedSystem
    plant: control.NonlinearIOSystem
    controller_system: control.NonlinearIOSystem
    controller: SteppedController
    vehicle: Vehicle

    @property
    def dt(self) -> float:
        """Control period [s]."""
        return float(self.system.dt)

    def initial_state(self, state: ArrayLike, s: float | None = None) -> NDArray[np.float64]:
        """The loop's start vector: vehicle ``state``, zero thrust, target at ``s``, no command.

        ``s`` defaults to the point of the path closest to the vehicle (as ``simulate``).
        """
        vehicle = self.vehicle
        state = vehicle.check_state(state, "initial_state")
        s0 = self.controller.reset(state, s)
        n = vehicle.n_thrusters
        return np.concatenate([state, np.zeros(n), [s0], np.zeros(n)])


def closed_loop(vehicle: Vehicle, path: Any, law: Any = "auto", allocator: Any = "qp", *,
                control_rate: float = 100.0, method: str = "rk4", substeps: int = 1,
                allocator_options: Mapping[str, Any] | None = None,
                effort: str = "efficiency", effort_linear: float = 0.0) -> ClosedLoop:
    """Build the sampled closed loop with :func:`control.interconnect`.

    Parameters are those of :func:`varact.sim.simulate` (``control_rate`` [Hz], ``method``
    ``"rk4"`` / ``"rk2"``, ``substeps`` plant steps per control period); ``path`` may also be
    a ready :class:`~varact.control.Controller` (then ``law``, ``allocator`` and the options
    are its own).
    """
    dt = 1.0 / check_positive("control_rate", control_rate)
    plant = sampled_plant(vehicle, dt, method=method, substeps=substeps, name="plant")
    if isinstance(path, Controller):
        made = path
        if abs(made.dt - dt) > 1e-12 * dt:
            raise ValidationError("control_rate", f"the controller's rate {made.control_rate:g} Hz",
                                  control_rate)
    else:
        made = law_controller(vehicle, path, law, allocator, control_rate=control_rate,
                              allocator_options=allocator_options, effort=effort,
                              effort_linear=effort_linear)
    controller = SteppedController(made)
    ctrl = controller_iosystem(controller, name="controller")
    names = vehicle.thruster_names
    system = control.interconnect(
        [plant, ctrl],
        inplist=[f"controller.{EFFICIENCY_INPUT_PREFIX}{name}" for name in names],
        inputs=[EFFICIENCY_INPUT_PREFIX + name for name in names],
        outlist=[f"plant.{label}" for label in STATE_NAMES]
        + [f"controller.{name}" for name in names],
        outputs=list(STATE_NAMES) + list(names),
        name="closed_loop")
    return ClosedLoop(system, plant, ctrl, controller, vehicle)


def closed_loop_response(loop: ClosedLoop, initial_state: ArrayLike, duration: float,
                         initial_s: float | None = None) -> control.TimeResponseData:
    """Run :func:`control.input_output_response` on ``loop`` for ``duration`` [s].

    The efficiency estimate fed to the controller is the vehicle's schedule at the sample
    times (the true efficiencies, as ``simulate`` uses by default).

    Raises
    ------
    ValidationError
        If the schedule depends on the state: an external input cannot carry it (use
        :func:`varact.sim.simulate`).
    """
    vehicle = loop.vehicle
    if vehicle.efficiency.depends_on_state:
        raise ValidationError("vehicle.efficiency", "a schedule of time only (it is the "
                              "closed loop's external input)", "a state-dependent schedule")
    duration = check_positive("duration", duration)
    dt = loop.dt
    steps = max(1, round(duration / dt))
    times = np.arange(steps) * dt
    estimate = np.column_stack([vehicle.efficiency(t, None) for t in times])
    start = loop.initial_state(initial_state, initial_s)
    return control.input_output_response(loop.system, times, estimate, start,
                                         return_states=True)
