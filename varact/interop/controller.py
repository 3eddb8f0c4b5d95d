"""The guidance-and-allocation controller as python-control I/O systems.

The controller maps the vehicle state and the efficiencies it believes to thruster commands:
the path follower (virtual target, law selection, laws C / C'), the allocation problem built
from the vehicle's constants, and the allocator. Its memory is explicit here so that
python-control can carry it as a state:

- ``s``: the virtual target's arc length [m];
- ``command_<name>``: the command of the previous control step [N] (rate limits of the
  allocation problem act against it).

:func:`controller_iosystem` gives the sampled controller, a discrete-time :func:`control.nlsys`
at the control period ``dt``: output = this step's command (direct feedthrough of the state),
update = ``s + s_dot dt`` (explicit Euler, as the closed loop does) and the new command.
:func:`continuous_controller_iosystem` gives the same law with ``s_dot`` integrated in
continuous time, the controller a linearisation of the closed loop needs.

python-control evaluates an interconnection's outputs several times per step (and the first
time with the connected inputs still zero), so one evaluation is cached per
``(t, state, input)``: the allocator runs once per distinct request, and the step that is
finally applied is the one :func:`varact.sim.simulate` computes.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import control
import numpy as np
from numpy.typing import NDArray

from varact._validation import check_positive
from varact.allocation import ProblemBuilder
from varact.plant.vehicle import STATE_NAMES, Vehicle

__all__ = [
    "COMMAND_STATE_PREFIX",
    "EFFICIENCY_INPUT_PREFIX",
    "LawController",
    "continuous_controller_iosystem",
    "controller_iosystem",
]

#: the sampled controller keeps the last command of thruster ``name`` as ``command_<name>``
COMMAND_STATE_PREFIX = "command_"
#: the efficiency estimate of thruster ``name`` is the input ``d_<name>``
EFFICIENCY_INPUT_PREFIX = "d_"


class LawController:
    """One control step of varact's closed loop as a function of explicit memory.

    Parameters
    ----------
    vehicle
        The vehicle model the controller believes (M, bias, geometry, limits).
    path
        The path (or ``None`` when ``law`` is a :class:`~varact.guidance.PathFollower`).
    law, allocator, allocator_options, effort, effort_linear
        As for :func:`varact.sim.simulate`.
    dt
        Control period [s] (rate limits of the allocation problem), or ``None`` for a
        continuous-time controller without rate limits.

    Notes
    -----
    :meth:`forces` evaluates one step with the target at ``s`` and the previous command
    given; it has no side effect on the law's outputs (the law selector only sees the
    actuation matrix, and a repeated request returns the cached result).
    """

    def __init__(self, vehicle: Vehicle, path: Any, law: Any = "auto",
                 allocator: Any = "qp", *, dt: float | None = None,
                 allocator_options: Mapping[str, Any] | None = None,
                 effort: str = "efficiency", effort_linear: float = 0.0):
        from varact.sim.loop import _as_allocator, _as_follower

        self.vehicle = vehicle
        self.follower = _as_follower(law, path, vehicle)
        self.target = self.follower.target
        self.allocator = _as_allocator(allocator, allocator_options)
        self.dt = None if dt is None else check_positive("dt", dt)
        rate_limits = vehicle.rate_limits if (
            self.dt is not None and np.isfinite(vehicle.rate_limits).any()) else None
        self.builder = ProblemBuilder(vehicle.lower, vehicle.upper,
                                      M_inv=vehicle.dynamics.M_inv,
                                      dead_zones=vehicle.dead_zones, rate_limits=rate_limits,
                                      dt=self.dt if rate_limits is not None else None,
                                      effort=effort, effort_linear=effort_linear)
        self._cache: dict[bytes, tuple[NDArray[np.float64], float]] = {}
        self._cache_time: float | None = None

    def reset(self, state: NDArray[np.float64], s: float | None = None) -> float:
        """Start a mission (target at ``s`` or at the closest point); return ``s`` [m]."""
        self._cache.clear()
        self._cache_time = None
        if hasattr(self.allocator, "reset"):
            self.allocator.reset()
        return self.follower.reset(np.asarray(state, dtype=float), s)

    def evaluate(self, t: float, state: NDArray[np.float64], s: float,
                 efficiency: NDArray[np.float64],
                 previous_command: NDArray[np.float64]) -> tuple[NDArray[np.float64], float]:
        """Return ``(command [N] (n,), s_dot [m/s])`` for one control step."""
        key = np.concatenate([[t, s], state, efficiency, previous_command]).tobytes()
        if t != self._cache_time:
            self._cache.clear()
            self._cache_time = t
        hit = self._cache.get(key)
        if hit is not None:
            return hit
        vehicle = self.vehicle
        A = vehicle.geometry * efficiency
        self.follower.s = float(s)
        stack = self.follower.tasks(t, state, A, vehicle.lower, vehicle.upper)
        if len(stack):
            problem = self.builder.build(stack, vehicle.dynamics.bias(state), A,
                                         previous_command, efficiency)
            command = np.array(self.allocator.allocate(problem).forces, dtype=float)
        elif self.dt is not None:  # nothing can be followed: ramp down within the rate limits
            step = vehicle.rate_limits * self.dt
            command = np.clip(np.zeros(vehicle.n_thrusters), previous_command - step,
                              previous_command + step)
        else:
            command = np.zeros(vehicle.n_thrusters)
        result = (command, float(stack.errors.s_dot))
        self._cache[key] = result
        return result

    def next_s(self, state: NDArray[np.float64], s: float, s_dot: float) -> float:
        """The target's arc length one control period later (clamped on an open path)."""
        return self.target.advance(state, s, self.dt, s_dot)[0]


def _labels(vehicle: Vehicle) -> tuple[list[str], list[str], list[str]]:
    names = vehicle.thruster_names
    inputs = list(STATE_NAMES) + [EFFICIENCY_INPUT_PREFIX + name for name in names]
    states = ["s"] + [COMMAND_STATE_PREFIX + name for name in names]
    return names, inputs, states


def controller_iosystem(controller: LawController,
                        name: str = "controller") -> control.NonlinearIOSystem:
    """The sampled controller as a discrete-time :func:`control.nlsys` (period ``controller.dt``).

    Returns
    -------
    control.NonlinearIOSystem
        Inputs ``x, y, theta_m, u, v, r`` and ``d_<name>`` (efficiency estimate); states
        ``s`` [m] and ``command_<name>`` [N] (previous command); outputs the commands,
        labelled by thruster name [N]. The initial state is ``[s0, 0, ..., 0]`` with ``s0``
        from :meth:`LawController.reset`.
    """
    if controller.dt is None:
        raise ValueError("controller_iosystem needs a LawController with a control period dt")
    names, inputs, states = _labels(controller.vehicle)

    def output(t, x, u, params):
        return controller.evaluate(t, u[:6], x[0], u[6:], x[1:])[0]

    def update(t, x, u, params):
        command, s_dot = controller.evaluate(t, u[:6], x[0], u[6:], x[1:])
        return np.concatenate([[controller.next_s(u[:6], x[0], s_dot)], command])

    return control.nlsys(update, output, inputs=inputs, outputs=list(names), states=states,
                         dt=controller.dt, name=name)


def continuous_controller_iosystem(controller: LawController,
                                   name: str = "controller") -> control.NonlinearIOSystem:
    """The law with its virtual target in continuous time, a :func:`control.nlsys`.

    State ``s`` [m] with ``s_dot = nu cos(psi) + k_s s1``; inputs as
    :func:`controller_iosystem`; outputs the thrust commands [N] computed at every instant
    (no sampling, no memory of a previous command: build the controller with ``dt=None``).
    """
    n = controller.vehicle.n_thrusters
    names, inputs, _ = _labels(controller.vehicle)
    zero = np.zeros(n)

    def output(t, x, u, params):
        return controller.evaluate(t, u[:6], x[0], u[6:], zero)[0]

    def update(t, x, u, params):
        return np.array([controller.evaluate(t, u[:6], x[0], u[6:], zero)[1]])

    return control.nlsys(update, output, inputs=inputs, outputs=list(names), states=["s"],
                         name=name)
