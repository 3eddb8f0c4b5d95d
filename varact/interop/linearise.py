"""Linearised path-error dynamics of the closed loop, by :func:`control.linearize`.

The continuous-time closed loop (the vehicle of :func:`vehicle_iosystem` with body-frame
disturbance inputs, and the law of :func:`continuous_controller_iosystem` with its virtual
target) is joined with :func:`control.interconnect`. On a path of constant curvature (a line,
a circle) that loop is invariant under the path's own motion (translation along a line,
rotation about a circle's centre), so its behaviour relative to the path is an autonomous
system in error coordinates. :func:`error_iosystem` is that system, a :func:`control.nlsys`:
it maps the error state to a vehicle state next to a fixed target point, evaluates the
interconnected loop there, and returns the rates of the errors (Frenet kinematics of
:mod:`varact.guidance.frenet`). :func:`linearised_path_errors` linearises it with
:func:`control.linearize` about steady following (all errors zero).

Error coordinates (SI units, angles in rad):

========================  =====================================================================
law C (rank 3 / rank 2)   ``s1, y1, chi = psi - delta(y1), speed_error = nu - nu_ref,
                          heading_error = theta_m - theta_d, r``
law C'                    ``s1, y1, chi, speed_error = u_rho - u_ref,
                          lateral_velocity = v_rho, r`` (velocity across the forward axis)
========================  =====================================================================

With rank-2 actuation law C does not control the heading: ``heading_error`` and ``r`` are then
internal dynamics that the path errors do not see (the system is block triangular), and the
returned system holds the four path errors only unless ``internal=True``.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass
from typing import Any

import control
import numpy as np
from numpy.typing import ArrayLike, NDArray

from varact._validation import check_positive
from varact.errors import ValidationError
from varact.guidance import AlongPath, FixedHeading
from varact.interop.controller import (
    EFFICIENCY_INPUT_PREFIX,
    SteppedController,
    continuous_controller_iosystem,
    law_controller,
)
from varact.interop.plant import DISTURBANCE_NAMES, vehicle_iosystem
from varact.plant.actuation import check_efficiency
from varact.plant.vehicle import STATE_NAMES, Vehicle

__all__ = [
    "C_PRIME_ERRORS",
    "C_ERRORS",
    "ErrorModel",
    "continuous_closed_loop",
    "error_iosystem",
    "linearised_path_errors",
]

#: error states of law C
C_ERRORS = ("s1", "y1", "chi", "speed_error", "heading_error", "r")
#: error states of law C'
C_PRIME_ERRORS = ("s1", "y1", "chi", "speed_error", "lateral_velocity", "r")


def continuous_closed_loop(vehicle: Vehicle, path: Any, law: Any = "auto",
                           allocator: Any = "pinv-zeta", *,
                           efficiency: ArrayLike | None = None
                           ) -> tuple[control.InterconnectedSystem, SteppedController]:
    """The continuous-time closed loop (no sampling), built with :func:`control.interconnect`.

    Inputs ``X_d, Y_d, N_d`` (body-frame disturbance [N, N, N m]) and ``d_<name>`` (the
    efficiencies the controller believes); states ``x .. r`` and ``s``; outputs ``x .. r``.
    The plant runs with the efficiencies ``efficiency`` (default the schedule at
    t = 0).
    """
    d = check_efficiency(vehicle.efficiency(0.0, None) if efficiency is None else efficiency,
                         vehicle.n_thrusters)
    plant = vehicle_iosystem(vehicle, disturbance=True, efficiency=d, name="plant")
    controller = SteppedController(law_controller(vehicle, path, law, allocator,
                                                  control_rate=None))
    ctrl = continuous_controller_iosystem(controller, name="controller")
    names = vehicle.thruster_names
    system = control.interconnect(
        [plant, ctrl],
        inplist=[f"plant.{label}" for label in DISTURBANCE_NAMES]
        + [f"controller.{EFFICIENCY_INPUT_PREFIX}{name}" for name in names],
        inputs=list(DISTURBANCE_NAMES) + [EFFICIENCY_INPUT_PREFIX + name for name in names],
        outlist=[f"plant.{label}" for label in STATE_NAMES],
        outputs=list(STATE_NAMES), name="continuous_loop")
    return system, controller


def _constant_curvature(path: Any, s0: float) -> float:
    length = path.length
    samples = [path.evaluate(s) for s in np.linspace(0.0, length, 7)]
    kappa = samples[0].curvature
    if any(abs(p.curvature - kappa) > 1e-12 or abs(p.curvature_rate) > 1e-12 for p in samples):
        raise ValidationError("path", "a path of constant curvature (a line or a circle), "
                              "along which following is steady", path)
    return float(kappa)


@dataclass
class ErrorModel:
    """The closed loop in error coordinates, and where it was built.

    Attributes
    ----------
    system
        A continuous-time :func:`control.nlsys`: states ``states``, inputs ``X_d, Y_d, N_d``,
        outputs the states.
    states
        Error-state labels.
    mode
        The guidance mode the controller runs (``"C+orientation"``, ``"C"``, ``"C'"`` or
        ``"vectoring"``).
    equilibrium
        Steady following in error coordinates.
    curvature
        Path curvature [1/m].
    speed
        Steady speed nu [m/s].
    loop
        The interconnected continuous closed loop (physical coordinates).
    controller
        The :class:`SteppedController` in it.
    """

    system: control.NonlinearIOSystem
    states: tuple[str, ...]
    mode: str
    equilibrium: NDArray[np.float64]
    curvature: float
    speed: float
    loop: control.InterconnectedSystem
    controller: SteppedController


def error_iosystem(vehicle: Vehicle, path: Any, law: Any = "auto",
                   allocator: Any = "pinv-zeta", *, efficiency: ArrayLike | None = None,
                   s0: float | None = None) -> ErrorModel:
    """The closed loop on a line or circle as an I/O system in error coordinates.

    Parameters
    ----------
    vehicle, path, law, allocator
        As for :func:`varact.sim.simulate` (``allocator`` default ``"pinv-zeta"``: the
        report's exact, smooth allocation; a QP gives the same where no limit is active).
    efficiency
        Efficiencies (n,) of the plant and of the controller's belief (default the
        vehicle's schedule at t = 0).
    s0
        Target point the errors are measured from [m] (default: the middle of an open
        path, 0 on a closed one); the result does not depend on it.
    """
    loop, controller = continuous_closed_loop(vehicle, path, law, allocator,
                                              efficiency=efficiency)
    d = check_efficiency(vehicle.efficiency(0.0, None) if efficiency is None else efficiency,
                         vehicle.n_thrusters)
    follower = controller.controller.follower
    target = follower.target
    if s0 is None:
        s0 = 0.0 if path_closed(target.path) else 0.5 * target.path.length
    kappa = _constant_curvature(target.path, s0)
    point = target.path.evaluate(s0)
    tc, tn = (math.cos(point.heading), math.sin(point.heading)), \
        (-math.sin(point.heading), math.cos(point.heading))
    approach = follower.approach
    nu_ref = float(follower.speed(0.0)[0])
    controller.reset(np.array([point.x, point.y, point.heading, nu_ref, 0.0, 0.0]), s0)
    probe = np.array([point.x, point.y, point.heading, nu_ref, 0.0, kappa * nu_ref])
    follower.tasks(0.0, probe, vehicle.geometry * d, vehicle.lower, vehicle.upper)
    mode = follower.mode
    if mode in ("C", "C+orientation"):
        states, offset = C_ERRORS, _heading_offset(follower, point.heading, kappa)
        axis = 0.0
    elif mode in ("C'", "vectoring"):
        states, offset = (C_PRIME_ERRORS if mode == "C'" else C_ERRORS), 0.0
        axis = follower.decision.forward_axis if follower.law == "auto" else \
            follower.forward_axis
    else:
        raise ValidationError("law", "a law with a linearisation here (C, C+orientation, "
                              "C', vectoring)", mode)
    ca, sa = math.cos(axis), math.sin(axis)
    inputs_d = np.asarray(d, dtype=float)
    prime = mode == "C'"

    def to_physical(z: NDArray[np.float64]) -> NDArray[np.float64]:
        s1, y1, chi, speed_error, fifth, r = z
        psi = chi + approach(y1)
        if prime:
            u_rho, v_rho = nu_ref + speed_error, fifth
            u, v = ca * u_rho - sa * v_rho, sa * u_rho + ca * v_rho
            theta = point.heading + psi - math.atan2(v, u)
        else:
            theta = point.heading + offset + fifth
            beta = psi - (theta - point.heading)
            nu = nu_ref + speed_error
            u, v = nu * math.cos(beta), nu * math.sin(beta)
        x = point.x + tc[0] * s1 + tn[0] * y1
        y = point.y + tc[1] * s1 + tn[1] * y1
        return np.array([x, y, theta, u, v, r, s0])

    def update(t, z, w, params):
        X = to_physical(z)
        Xdot = loop._rhs(t, X, np.concatenate([w, inputs_d]))
        s1, y1 = z[0], z[1]
        _, _, _, u, v, r, _ = X
        x_dot, y_dot, theta_dot, u_dot, v_dot, r_dot, s_dot = Xdot
        s1_dot = tc[0] * x_dot + tc[1] * y_dot - s_dot * (1.0 - kappa * y1)
        y1_dot = tn[0] * x_dot + tn[1] * y_dot - kappa * s_dot * s1
        nu2 = u * u + v * v
        beta_dot = (u * v_dot - v * u_dot) / nu2
        psi_dot = theta_dot + beta_dot - kappa * s_dot
        chi_dot = psi_dot - approach.rates(y1, y1_dot)[1]
        if prime:
            speed_dot = ca * u_dot + sa * v_dot
            fifth_dot = -sa * u_dot + ca * v_dot
        else:
            speed_dot = (u * u_dot + v * v_dot) / math.sqrt(nu2)
            fifth_dot = theta_dot - kappa * s_dot
        return np.array([s1_dot, y1_dot, chi_dot, speed_dot, fifth_dot, r_dot])

    system = control.nlsys(update, None, inputs=list(DISTURBANCE_NAMES), states=list(states),
                           outputs=list(states), name=f"path_errors_{mode}")
    equilibrium = np.array([0.0, 0.0, 0.0, 0.0, 0.0 if mode != "vectoring" else -axis,
                            kappa * nu_ref])
    speed = nu_ref
    if (prime and kappa != 0.0) or mode == "vectoring":
        # steady sway (C' on a circle) or heading (vectoring: the axis along the wanted force)
        # free: the fifth state and r; held: the path errors; zero: chi_dot and its rate
        with warnings.catch_warnings():  # 2 unknowns, 2 equations: python-control counts 8
            warnings.simplefilter("ignore", UserWarning)
            point_eq = control.find_operating_point(system, equilibrium, np.zeros(3),
                                                    state_indices=[0, 1, 2, 3],
                                                    input_indices=[0, 1, 2],
                                                    deriv_indices=[2, 4])
        equilibrium = np.asarray(point_eq.states, dtype=float)
        residual = np.abs(system.dynamics(0.0, equilibrium, np.zeros(3))).max()
        if residual > 1e-8:
            raise ValidationError("path", f"a path on which law {mode} has a steady state",
                                  f"none found (residual rate {residual:.3g})")
        if prime:
            speed = math.hypot(nu_ref, equilibrium[4])
    return ErrorModel(system, tuple(states), mode, equilibrium, kappa, speed, loop, controller)


def path_closed(path: Any) -> bool:
    """Whether ``path`` is closed (a circle)."""
    return bool(getattr(path, "closed", False))


def _heading_offset(follower: Any, path_heading: float, kappa: float) -> float:
    """theta_d - theta_c of the orientation target in steady following."""
    target = follower.law_c.orientation
    if target is None or not follower.decision.orientation:
        return 0.0
    if isinstance(target, AlongPath):
        return target.offset
    if isinstance(target, FixedHeading) and kappa == 0.0:
        return target.heading - path_heading
    raise ValidationError("orientation", "AlongPath (or FixedHeading on a line): a target "
                          "steady in the path frame", target)


def linearised_path_errors(vehicle: Vehicle, path: Any, law: Any = "auto",
                           allocator: Any = "pinv-zeta", *,
                           efficiency: ArrayLike | None = None, internal: bool = False,
                           eps: float = 1e-7) -> control.StateSpace:
    """Linearise the closed loop about steady following of a line or circle.

    Parameters
    ----------
    vehicle, path, law, allocator, efficiency
        See :func:`error_iosystem`.
    internal
        With rank-2 law C, keep the uncontrolled heading states (``heading_error``, ``r``);
        by default only the four path errors are returned.
    eps
        Finite-difference step of :func:`control.linearize`.

    Returns
    -------
    control.StateSpace
        States and outputs in error coordinates (``C = I``), inputs ``X_d, Y_d, N_d``
        (body-frame disturbance [N, N, N m]).

    Raises
    ------
    ValidationError
        For a path of varying curvature, or a law or orientation target without a steady
        state in the path frame.
    """
    model = error_iosystem(vehicle, path, law, allocator, efficiency=efficiency)
    eps = check_positive("eps", eps)
    linear = control.linearize(model.system, model.equilibrium, np.zeros(3), eps=eps,
                               copy_names=True, name=f"linearised_{model.mode}")
    if model.mode == "C" and not internal:
        keep = [0, 1, 2, 3]
        coupling = np.abs(linear.A[np.ix_(keep, [4, 5])]).max()
        scale = max(1.0, np.abs(linear.A[np.ix_(keep, keep)]).max())
        if coupling > 1e-4 * scale:  # pragma: no cover - law C decouples the heading
            raise RuntimeError(f"the heading feeds the path errors ({coupling:.3g}): the "
                               "path-error subsystem is not autonomous")
        labels = [model.states[i] for i in keep]
        return control.ss(linear.A[np.ix_(keep, keep)], linear.B[keep], np.eye(4),
                          np.zeros((4, 3)), states=labels, outputs=labels,
                          inputs=list(DISTURBANCE_NAMES), name=linear.name)
    return linear
