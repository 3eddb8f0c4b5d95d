"""The controller (:class:`varact.control.Controller`) as python-control I/O systems.

The controller maps the vehicle state and the efficiencies it believes to thruster commands.
Its memory is made explicit so that python-control can carry it as a state:

- ``s``: the virtual target's arc length [m];
- ``command_<name>``: the command of the previous control step [N] (rate limits of the
  allocation problem act against it).

:func:`controller_iosystem` gives the sampled controller, a discrete-time :func:`control.nlsys`
at the control period: output = this step's command (direct feedthrough of the state), update
= the target advanced by one period (as :meth:`Controller.step` does) and the new command.
:func:`continuous_controller_iosystem` gives the same law with ``s_dot`` integrated in
continuous time and no rate limits, the controller a linearisation of the closed loop needs.

python-control evaluates an interconnection's outputs several times per step (the first time
with the connected inputs still zero), so :class:`SteppedController` caches one step per
``(t, s, state, estimate, previous command)``: the allocator runs once per distinct request,
and the step finally applied is the one :func:`varact.sim.simulate` computes. The law selector
only sees the actuation matrix (from the estimate, an external input that is right in every
pass), so the extra evaluations do not move it.
"""

from __future__ import annotations

from collections.abc import Mapping
from types import SimpleNamespace
from typing import Any

import control
import numpy as np
from numpy.typing import NDArray

from varact._validation import check_positive
from varact.control import Controller, ControlOutput
from varact.errors import ValidationError
from varact.plant.vehicle import STATE_NAMES, Vehicle

__all__ = [
    "COMMAND_STATE_PREFIX",
    "EFFICIENCY_INPUT_PREFIX",
    "SteppedController",
    "continuous_controller_iosystem",
    "controller_iosystem",
]

#: the sampled controller keeps the last command of thruster ``name`` as ``command_<name>``
COMMAND_STATE_PREFIX = "command_"
#: the efficiency estimate of thruster ``name`` is the input ``d_<name>``
EFFICIENCY_INPUT_PREFIX = "d_"


class SteppedController:
    """A :class:`~varact.control.Controller` stepped from explicit memory, with a cache.

    Parameters
    ----------
    controller
        The controller; its target arc length and previous command are set from the
        I/O system's state before every step.
    """

    def __init__(self, controller: Controller):
        if not isinstance(controller, Controller):
            raise ValidationError("controller", "a varact.control.Controller", controller)
        if getattr(controller, "current_observer", None) is not None:
            raise ValidationError("controller", "a controller without a current observer (its "
                                  "estimate is memory the I/O system does not carry)",
                                  "current_observer set")
        self.controller = controller
        self._cache: dict[bytes, tuple[ControlOutput, float]] = {}
        self._cache_time: float | None = None

    @property
    def dt(self) -> float:
        """Control period [s]."""
        return self.controller.dt

    def reset(self, state: NDArray[np.float64], s: float | None = None) -> float:
        """Start a mission (target at ``s`` or at the closest point); return ``s`` [m]."""
        self._cache.clear()
        self._cache_time = None
        self.controller.reset(state, s)
        return float(self.controller.s)

    def step(self, t: float, state: NDArray[np.float64], s: float,
             efficiency: NDArray[np.float64],
             previous_command: NDArray[np.float64]) -> tuple[ControlOutput, float]:
        """One control step from target ``s`` [m] and ``previous_command`` [N].

        Returns the controller's output and the target's arc length one period later [m].
        """
        key = np.concatenate([[s], state, efficiency, previous_command]).tobytes()
        if t != self._cache_time:
            self._cache.clear()
            self._cache_time = t
        hit = self._cache.get(key)
        if hit is not None:
            return hit
        controller = self.controller
        controller.set_memory(s, previous_command)
        out = controller.step(t, state, efficiency)
        result = (out, float(controller.follower.s))
        self._cache[key] = result
        return result


def _labels(names: list[str]) -> tuple[list[str], list[str]]:
    inputs = list(STATE_NAMES) + [EFFICIENCY_INPUT_PREFIX + name for name in names]
    states = ["s"] + [COMMAND_STATE_PREFIX + name for name in names]
    return inputs, states


def controller_iosystem(controller: Controller | SteppedController,
                        name: str = "controller") -> control.NonlinearIOSystem:
    """The sampled controller as a discrete-time :func:`control.nlsys` (its control period).

    Returns
    -------
    control.NonlinearIOSystem
        Inputs ``x, y, theta_m, u, v, r`` and ``d_<name>`` (efficiency estimate); states
        ``s`` [m] and ``command_<name>`` [N] (previous command); outputs the commands,
        labelled by thruster name [N]. Start from ``[s0, 0, ..., 0]``, ``s0`` from
        :meth:`SteppedController.reset`. The wrapper is the system's ``stepped`` attribute.
    """
    stepped = controller if isinstance(controller, SteppedController) else \
        SteppedController(controller)
    names = stepped.controller.thruster_names
    inputs, states = _labels(names)

    def output(t, x, u, params):
        return stepped.step(t, u[:6], x[0], u[6:], x[1:])[0].forces

    def update(t, x, u, params):
        out, s_next = stepped.step(t, u[:6], x[0], u[6:], x[1:])
        return np.concatenate([[s_next], out.forces])

    system = control.nlsys(update, output, inputs=inputs, outputs=list(names), states=states,
                           dt=stepped.dt, name=name)
    system.stepped = stepped
    return system


def law_controller(vehicle: Vehicle, path: Any, law: Any = "auto", allocator: Any = "qp", *,
                   control_rate: float | None = 100.0,
                   allocator_options: Mapping[str, Any] | None = None,
                   effort: str = "efficiency", effort_linear: float = 0.0) -> Controller:
    """A :class:`~varact.control.Controller` for ``vehicle``; ``control_rate=None``: no rate limits.

    Without a control rate (a continuous-time controller) the allocation problem gets no
    rate-limit rows; the controller's period is then only a formality (1 kHz).
    """
    model: Any = vehicle
    if control_rate is None:
        model = SimpleNamespace(geometry=vehicle.geometry, lower=vehicle.lower,
                                upper=vehicle.upper, dead_zones=vehicle.dead_zones,
                                rate_limits=np.full(vehicle.n_thrusters, np.inf),
                                thruster_names=vehicle.thruster_names,
                                dynamics=vehicle.dynamics)
        control_rate = 1000.0
    return Controller(model, path, allocator, law=law, allocator_options=allocator_options,
                      control_rate=check_positive("control_rate", control_rate), effort=effort,
                      effort_linear=effort_linear)


def continuous_controller_iosystem(controller: Controller | SteppedController,
                                   name: str = "controller") -> control.NonlinearIOSystem:
    """The law with its virtual target in continuous time, a :func:`control.nlsys`.

    State ``s`` [m] with ``s_dot = nu cos(psi) + k_s s1``; inputs as
    :func:`controller_iosystem`; outputs the thrust commands [N] computed at every instant
    from a zero previous command (build the controller without rate limits:
    :func:`law_controller` with ``control_rate=None``).
    """
    stepped = controller if isinstance(controller, SteppedController) else \
        SteppedController(controller)
    names = stepped.controller.thruster_names
    inputs, _ = _labels(names)
    zero = np.zeros(len(names))

    def output(t, x, u, params):
        return stepped.step(t, u[:6], x[0], u[6:], zero)[0].forces

    def update(t, x, u, params):
        out = stepped.step(t, u[:6], x[0], u[6:], zero)[0]
        return np.array([0.0 if out.errors is None else out.errors.s_dot])

    system = control.nlsys(update, output, inputs=inputs, outputs=list(names), states=["s"],
                           name=name)
    system.stepped = stepped
    return system
