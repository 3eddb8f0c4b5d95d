"""A vehicle: thrusters, their efficiencies, and a dynamics model, integrated in time."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from varact._validation import as_finite_array, check_positive
from varact.errors import ValidationError
from varact.plant.actuation import actuation_matrix, check_efficiency
from varact.plant.actuator import ActuatorModel
from varact.plant.current import ConstantCurrent, CurrentField, body_current
from varact.plant.derivative import PlanarDerivative
from varact.plant.disturbance import Disturbance, StateNoise
from varact.plant.dynamics.base import Dynamics
from varact.plant.efficiency import VehicleEfficiency
from varact.plant.stepper import PlantStepper
from varact.plant.thruster import Thruster

__all__ = ["STATE_NAMES", "Vehicle"]

#: Order of the state vector: inertial position [m], heading [rad], body velocity
#: (surge [m/s], sway [m/s], yaw rate [rad/s]).
STATE_NAMES = ("x", "y", "theta_m", "u", "v", "r")


class Vehicle:
    """A planar vehicle driven by fixed-direction thrusters.

    The state is ``[x, y, theta_m, u, v, r]``: inertial position [m], heading [rad] and the
    body-frame velocity (surge [m/s], sway [m/s], yaw rate [rad/s]). Kinematics:
    ``(x_dot, y_dot) = R(theta_m) (u, v)``, ``theta_m_dot = r``; kinetics:
    ``M nu_dot + n(nu) = A f`` with ``A = A' diag(d(t, state))``.

    Parameters
    ----------
    thrusters
        The thrusters (at least one).
    dynamics
        A :class:`~varact.plant.dynamics.Dynamics` model.
    efficiency
        A :class:`~varact.plant.efficiency.VehicleEfficiency` (default: all ones), or a
        mapping/sequence accepted by its constructor.
    name
        Optional label.
    current
        Optional :class:`~varact.plant.current.CurrentField` (or ``(V_x, V_y)`` [m/s] for a
        constant one). The state keeps the velocity over ground, so the kinematics are
        unchanged; the fluid terms act on ``nu_r = nu - nu_c`` (Fossen's relative-velocity
        form, :meth:`~varact.plant.dynamics.Dynamics.bias_in_current`). ``None`` (default)
        runs exactly the still-water arithmetic.
    disturbance
        Optional :class:`~varact.plant.disturbance.Disturbance`, a force added to ``tau``.
    state_noise
        Optional :class:`~varact.plant.disturbance.StateNoise`, applied by
        :meth:`measured_state` (what a loop hands to its controller), never to the plant.
    """

    def __init__(
        self,
        thrusters: Sequence[Thruster],
        dynamics: Dynamics,
        efficiency: VehicleEfficiency | dict | Sequence | None = None,
        name: str | None = None,
        current: CurrentField | ArrayLike | None = None,
        disturbance: Disturbance | None = None,
        state_noise: StateNoise | None = None,
    ):
        self.geometry = actuation_matrix(thrusters)
        self.geometry.setflags(write=False)
        self.thrusters: tuple[Thruster, ...] = tuple(thrusters)
        self.n_thrusters = len(self.thrusters)
        if not isinstance(dynamics, Dynamics):
            raise ValidationError("dynamics", "a varact.plant.dynamics.Dynamics model", dynamics)
        self.dynamics = dynamics
        if efficiency is None:
            efficiency = VehicleEfficiency(self.n_thrusters)
        elif not isinstance(efficiency, VehicleEfficiency):
            efficiency = VehicleEfficiency(self.n_thrusters, efficiency)
        if efficiency.n != self.n_thrusters:
            raise ValidationError("efficiency", f"a schedule for {self.n_thrusters} thrusters",
                                  f"one for {efficiency.n}")
        self.efficiency = efficiency
        self.actuator = ActuatorModel(self.thrusters)
        self.lower = self.actuator.lower
        self.upper = self.actuator.upper
        self.dead_zones = self.actuator.dead_zones
        self.rate_limits = self.actuator.rate_limits
        self.name = name
        if current is not None and not isinstance(current, CurrentField):
            current = ConstantCurrent(current)
        if current is not None and not dynamics.supports_current:
            raise ValidationError("current", "a dynamics model that separates rigid-body and "
                                  "fluid terms (added_mass_matrix set)", repr(dynamics))
        self.current: CurrentField | None = current
        if disturbance is not None and not isinstance(disturbance, Disturbance):
            raise ValidationError("disturbance", "a varact.plant.disturbance.Disturbance",
                                  disturbance)
        self.disturbance = disturbance
        if state_noise is not None and not isinstance(state_noise, StateNoise):
            raise ValidationError("state_noise", "a varact.plant.disturbance.StateNoise",
                                  state_noise)
        self.state_noise = state_noise
        self._planar: PlanarDerivative | None = None

    @property
    def planar_derivative(self) -> PlanarDerivative:
        """The state derivative on floats (:class:`~varact.plant.derivative.PlanarDerivative`).

        Built on first use, and again if the dynamics, current or disturbance was replaced.
        """
        planar = getattr(self, "_planar", None)
        if planar is None or planar.dynamics is not self.dynamics \
                or planar.current is not self.current \
                or planar.disturbance is not self.disturbance \
                or planar.geometry is not self.geometry:
            planar = self._planar = PlanarDerivative(self)
        return planar

    def __getstate__(self) -> dict:
        state = self.__dict__.copy()
        state["_planar"] = None  # rebuilt at first use
        return state

    @property
    def thruster_names(self) -> list[str]:
        """Thruster labels: their ``name``, else ``"T1"`` ... ``"Tn"`` (1-based, as in figures)."""
        return [t.name or f"T{i + 1}" for i, t in enumerate(self.thrusters)]

    def with_efficiency(self, efficiency: VehicleEfficiency | dict | Sequence) -> Vehicle:
        """Return the same vehicle with another efficiency schedule."""
        return Vehicle(self.thrusters, self.dynamics, efficiency, self.name,
                       current=self.current, disturbance=self.disturbance,
                       state_noise=self.state_noise)

    def with_environment(
        self,
        current: CurrentField | ArrayLike | None = None,
        disturbance: Disturbance | None = None,
        state_noise: StateNoise | None = None,
    ) -> Vehicle:
        """Return the same vehicle in another environment (``None`` removes an item)."""
        return Vehicle(self.thrusters, self.dynamics, self.efficiency, self.name,
                       current=current, disturbance=disturbance, state_noise=state_noise)

    def measured_state(self, t: float, state: ArrayLike) -> NDArray[np.float64]:
        """Return the state a controller sees at ``t``: ``state`` plus the state noise, if any.

        Without ``state_noise`` this is ``state`` itself (no copy).
        """
        if self.state_noise is None:
            return state  # type: ignore[return-value]
        return self.state_noise.apply(t, state)

    def body_current(
        self, t: float, state: ArrayLike
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Return the body-frame current ``nu_c`` and its rate (zeros without a current)."""
        if self.current is None:
            return np.zeros(3), np.zeros(3)
        return body_current(self.current, t, np.asarray(state, dtype=float))

    def check_state(self, state: ArrayLike, name: str = "state") -> NDArray[np.float64]:
        """Return ``state`` as a finite (6,) array ``[x, y, theta_m, u, v, r]``."""
        return as_finite_array(name, state, (6,))

    def efficiency_at(self, t: float, state: ArrayLike | None = None) -> NDArray[np.float64]:
        """Return the efficiencies d(t, state), shape (n,)."""
        return self.efficiency(t, state)

    def actuation_matrix(
        self, t: float, state: ArrayLike | None = None, efficiency: ArrayLike | None = None
    ) -> NDArray[np.float64]:
        """Return ``A = A' diag(d)`` (3 x n) at time ``t`` and ``state``.

        ``efficiency`` overrides the schedule (e.g. a controller's estimate).
        """
        if efficiency is None:
            d = self.efficiency(t, state)
        else:
            d = check_efficiency(efficiency, self.n_thrusters)
        return self.geometry * d

    def derivative(
        self,
        t: float,
        state: NDArray[np.float64],
        forces: NDArray[np.float64],
        efficiency: ArrayLike | None = None,
    ) -> NDArray[np.float64]:
        """Return the state derivative for thrust ``forces`` [N] (before efficiency).

        The efficiency is evaluated at ``(t, state)`` unless given. A disturbance adds to
        ``tau``; a current changes the fluid terms (see the class docstring).
        """
        d = self.efficiency.shared_value(t, state) if efficiency is None else efficiency
        planar = self.planar_derivative
        values = state.tolist() if isinstance(state, np.ndarray) else [float(v) for v in state]
        return np.array(planar(t, values, planar.tau(d, forces)))

    def step(
        self,
        t: float,
        state: ArrayLike,
        forces: ArrayLike,
        dt: float,
        method: str = "rk4",
        substeps: int = 1,
    ) -> NDArray[np.float64]:
        """Integrate over ``[t, t + dt]`` with the thrust ``forces`` [N] held constant.

        ``forces`` is what the thrusters produce (after the actuator model, before the
        efficiency, which is applied inside as d(t, state) so a state-dependent efficiency
        acts continuously). ``method`` is ``"rk4"`` (default), ``"rk2"`` or ``"adaptive"``
        (scipy ``solve_ivp``); ``substeps`` fixed steps are taken inside ``dt``.
        """
        state = self.check_state(state)
        forces = as_finite_array("forces", forces, (self.n_thrusters,))
        dt = check_positive("dt", dt)
        return PlantStepper(self, method, substeps).step(t, state, forces, dt)

    def to_iosystem(self, **options):
        """Return the vehicle as a continuous-time ``control.nlsys`` (python-control).

        States and outputs ``x, y, theta_m, u, v, r``, inputs the thrust of each thruster
        [N] labelled by thruster name, the efficiencies as the parameter ``efficiency``.
        Options: see :func:`varact.interop.vehicle_iosystem`.
        """
        from varact.interop.plant import vehicle_iosystem

        return vehicle_iosystem(self, **options)

    def __repr__(self) -> str:
        label = f"{self.name!r}, " if self.name else ""
        return f"Vehicle({label}{self.n_thrusters} thrusters, {self.dynamics!r})"
