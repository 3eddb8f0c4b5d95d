"""The plant as python-control I/O systems: continuous time, and sampled with varact's integrator.

:func:`vehicle_iosystem` wraps :meth:`varact.plant.Vehicle.derivative` in a continuous-time
:func:`control.nlsys`: states ``x, y, theta_m, u, v, r`` [m, m, rad, m/s, m/s, rad/s], inputs
the thrust of each thruster [N] (labelled by thruster name), optionally a body-frame disturbance
``(X_d, Y_d, N_d)`` [N, N, N m], outputs the states. The efficiencies are the parameter
``efficiency``: ``None`` (default) evaluates the vehicle's schedule ``d(t, state)``, an array
(n,) holds them fixed (what a linearisation about an operating point wants).

:func:`sampled_plant` turns that continuous system into a discrete-time one at a control period
``dt``: zero-order hold of the command, varact's actuator model (saturation, dead zone, rate
limit against the previous thrust, which is therefore a state), and one :func:`integrate` call
with the same scheme and substeps as :func:`varact.sim.simulate`. A closed loop of it with the
discrete-time controller reproduces ``simulate`` step for step.
"""

from __future__ import annotations

from collections.abc import Sequence

import control
import numpy as np
from numpy.typing import NDArray

from varact._validation import check_positive
from varact.errors import ValidationError
from varact.plant.actuation import check_efficiency
from varact.plant.integrators import INTEGRATORS, integrate
from varact.plant.vehicle import STATE_NAMES, Vehicle

__all__ = ["DISTURBANCE_NAMES", "THRUST_STATE_PREFIX", "sampled_plant", "vehicle_iosystem"]

#: labels of the optional body-frame disturbance inputs [N, N, N m]
DISTURBANCE_NAMES = ("X_d", "Y_d", "N_d")
#: the sampled plant keeps the last applied thrust of thruster ``name`` as state ``thrust_<name>``
THRUST_STATE_PREFIX = "thrust_"


def _efficiency(vehicle: Vehicle, t: float, state: NDArray[np.float64],
                params: dict) -> NDArray[np.float64]:
    fixed = params.get("efficiency")
    if fixed is None:
        return vehicle.efficiency(t, state)
    return check_efficiency(fixed, vehicle.n_thrusters)


def vehicle_iosystem(vehicle: Vehicle, *, disturbance: bool = False,
                     efficiency: Sequence[float] | None = None,
                     name: str | None = None) -> control.NonlinearIOSystem:
    """The vehicle as a continuous-time :func:`control.nlsys`.

    Parameters
    ----------
    vehicle
        The plant.
    disturbance
        Add the body-frame disturbance inputs ``X_d, Y_d, N_d`` [N, N, N m] after the thrusts
        (they add to the thrusters' generalised force ``A' diag(d) f``).
    efficiency
        Default value of the parameter ``efficiency`` (n,) in [0, 1]; ``None`` uses the
        vehicle's schedule ``d(t, state)``.
    name
        System name (default the vehicle's name, else ``"vehicle"``).

    Returns
    -------
    control.NonlinearIOSystem
        States and outputs ``x, y, theta_m, u, v, r``; inputs the thruster names (thrust [N]
        before efficiency) and, with ``disturbance``, ``X_d, Y_d, N_d``.
    """
    if not isinstance(vehicle, Vehicle):
        raise ValidationError("vehicle", "a varact.plant.Vehicle", vehicle)
    n = vehicle.n_thrusters
    if efficiency is not None:
        efficiency = check_efficiency(efficiency, n)
    names = vehicle.thruster_names
    if len(set(names)) != n:
        raise ValidationError("vehicle.thrusters", "distinct thruster names (they label the "
                              "inputs)", names)
    inputs = list(names) + (list(DISTURBANCE_NAMES) if disturbance else [])
    M_inv = vehicle.dynamics.M_inv
    geometry = vehicle.geometry

    def update(t, x, u, params):
        d = _efficiency(vehicle, t, x, params)
        if disturbance:
            nu_dot = M_inv @ (geometry @ (d * u[:n]) + u[n:] - vehicle.dynamics.bias(x))
            c, s = np.cos(x[2]), np.sin(x[2])
            return np.array([c * x[3] - s * x[4], s * x[3] + c * x[4], x[5], *nu_dot])
        return vehicle.derivative(t, x, u, d)

    return control.nlsys(update, None, inputs=inputs, outputs=list(STATE_NAMES),
                         states=list(STATE_NAMES), params={"efficiency": efficiency},
                         name=name or vehicle.name or "vehicle")


def sampled_plant(vehicle: Vehicle, dt: float, *, method: str = "rk4", substeps: int = 1,
                  name: str | None = None) -> control.NonlinearIOSystem:
    """The plant seen by a sampled-data controller: a discrete-time :func:`control.nlsys`.

    Over each period ``dt`` [s] the command is held, passed through the vehicle's actuator
    model (saturation, dead zone, rate limit against the previous thrust) and the continuous
    system of :func:`vehicle_iosystem` is integrated with ``method`` (``"rk4"`` or ``"rk2"``)
    in ``substeps`` fixed steps, as :func:`varact.sim.simulate` does.

    Returns
    -------
    control.NonlinearIOSystem
        Discrete time (``dt``); states ``x, y, theta_m, u, v, r`` then ``thrust_<name>`` (the
        thrust applied over the last period [N], zero at the start); inputs the commands
        (thruster names) [N]; outputs ``x .. r``.
    """
    dt = check_positive("dt", dt)
    if method not in INTEGRATORS:
        raise ValidationError("method", f"a fixed-step scheme, one of {sorted(INTEGRATORS)}",
                              method)
    continuous = vehicle_iosystem(vehicle)
    names = vehicle.thruster_names
    actuator = vehicle.actuator

    def update(t, x, u, params):
        state, previous = x[:6], x[6:]
        d = _efficiency(vehicle, t, state, params)
        thrust = actuator.apply_checked(np.asarray(u, dtype=float), previous, dt, d).thrust
        rhs = continuous.updfcn
        after = integrate(lambda time, z: rhs(time, z, thrust, params), t, state, dt,
                          method=method, substeps=substeps)
        return np.concatenate([after, thrust])

    def output(t, x, u, params):
        return x[:6]

    states = list(STATE_NAMES) + [THRUST_STATE_PREFIX + label for label in names]
    return control.nlsys(update, output, inputs=list(names), outputs=list(STATE_NAMES),
                         states=states, params={"efficiency": None}, dt=dt,
                         name=name or f"{vehicle.name or 'vehicle'}_sampled")
