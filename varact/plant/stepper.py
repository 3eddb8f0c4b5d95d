"""The plant over one control period: the vehicle integrated with the thrust held.

:class:`PlantStepper` is what the closed loop calls once per control step. It computes exactly
what ``integrate(lambda t, x: vehicle.derivative(t, x, thrust), t, state, dt, method,
substeps)`` computes, on Python floats (:mod:`varact.plant.derivative`,
:func:`~varact.plant.integrators.rk4_step_floats`), and evaluates the thrusters' force
``A' (d * f)`` only when the efficiencies change: a piecewise-constant schedule returns the same
values for a whole interval (:meth:`~varact.plant.VehicleEfficiency.shared_value`), so it is
evaluated once per interval, not at every Runge-Kutta stage.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from varact.errors import ValidationError
from varact.plant.integrators import FLOAT_INTEGRATORS, INTEGRATORS, integrate

__all__ = ["PlantStepper"]


class PlantStepper:
    """Integrate a vehicle over ``[t, t + dt]`` with the thrust held constant.

    Parameters
    ----------
    vehicle
        The :class:`~varact.plant.Vehicle`.
    method
        ``"rk4"``, ``"rk2"`` or ``"adaptive"`` (scipy, through
        :func:`~varact.plant.integrators.integrate` on the array derivative).
    substeps
        Fixed steps per control period (ignored by ``"adaptive"``).
    """

    def __init__(self, vehicle, method: str = "rk4", substeps: int = 1) -> None:
        if method != "adaptive" and method not in INTEGRATORS:
            raise ValidationError("method", f"one of {sorted(INTEGRATORS) + ['adaptive']}",
                                  method)
        if isinstance(substeps, bool) or not isinstance(substeps, (int, np.integer)) \
                or substeps < 1:
            raise ValidationError("substeps", "a positive integer", substeps)
        self.vehicle = vehicle
        self.method = method
        self.substeps = int(substeps)
        self._step = FLOAT_INTEGRATORS.get(method)

    def step(self, t: float, state: NDArray[np.float64], thrust: NDArray[np.float64],
             dt: float) -> NDArray[np.float64]:
        """Return the state at ``t + dt`` [s] from ``state`` at ``t`` under ``thrust`` [N].

        ``thrust`` is what the thrusters produce (after the actuator model, before the
        efficiencies, which are applied at every stage as d(time, stage state)).
        """
        vehicle = self.vehicle
        if self._step is None:
            return integrate(lambda time, x: vehicle.derivative(time, x, thrust), t, state, dt,
                             method=self.method, substeps=self.substeps)
        planar = vehicle.planar_derivative
        efficiency = vehicle.efficiency
        steady = efficiency.steady_value
        shared = efficiency.shared_value
        tau_of = planar.tau
        held: list = [None, None]  # the efficiencies of the last stage and their thrust force

        def rates(time: float, x: tuple[float, ...]) -> tuple[float, ...]:
            d = steady(time)
            if d is None:
                d = shared(time, np.array(x))
            if d is not held[0]:
                held[0], held[1] = d, tau_of(d, thrust)
            return planar(time, x, held[1])

        x = tuple(state.tolist())
        step = self._step
        if self.substeps == 1:
            return np.array(step(rates, t, x, dt))
        h = dt / self.substeps
        for k in range(self.substeps):
            x = step(rates, t + k * h, x, h)
        return np.array(x)
