"""The actuator model: what a thruster actually produces for a commanded thrust.

Applied once per control step, in this order: saturation to [f_min, f_max], the dead zone
(0 < |command| < z gives zero thrust, the edge |command| = z produces thrust: the one
definition of :mod:`varact.dead_zone`), the rate limit against the previously applied thrust
over dt, and finally the efficiency d_i, which scales the thrust that reaches the body.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from varact._validation import as_finite_array, check_positive
from varact.dead_zone import inside_dead_zone
from varact.plant.actuation import check_efficiency
from varact.plant.thruster import Thruster

__all__ = ["ActuatorModel", "ActuatorOutput"]


@dataclass(frozen=True)
class ActuatorOutput:
    """What the actuators did with a command.

    Attributes
    ----------
    command
        The commanded thrust [N] (n,).
    thrust
        Thrust produced after saturation, dead zone and rate limit [N] (n,).
    effective
        ``efficiency * thrust``: the force that reaches the body along each thruster [N].
    saturated
        Thrusters whose command was outside [f_min, f_max].
    in_dead_zone
        Thrusters whose (saturated) command was non-zero but inside the dead zone.
    rate_limited
        Thrusters whose change from the previous thrust exceeded ``rate_limit * dt``.
    """

    command: NDArray[np.float64]
    thrust: NDArray[np.float64]
    effective: NDArray[np.float64]
    saturated: NDArray[np.bool_]
    in_dead_zone: NDArray[np.bool_]
    rate_limited: NDArray[np.bool_]


class ActuatorModel:
    """Saturation, dead zone, rate limit and efficiency of a set of thrusters.

    Parameters
    ----------
    thrusters
        The thrusters, whose limits, dead zones and rate limits are used.
    """

    def __init__(self, thrusters: Sequence[Thruster]):
        self.thrusters = tuple(thrusters)
        self.n = len(self.thrusters)
        self.lower = np.array([t.f_min for t in self.thrusters])
        self.upper = np.array([t.f_max for t in self.thrusters])
        self.dead_zones = np.array([t.dead_zone for t in self.thrusters])
        self.rate_limits = np.array(
            [np.inf if t.rate_limit is None else t.rate_limit for t in self.thrusters]
        )
        self._has_rate_limits = bool(np.isfinite(self.rate_limits).any())
        # (dt, per thruster (f_min, f_max, dead zone, rate_limit * dt)) as floats, for
        # thrust() (the closed loop's hot path); replaced as one tuple (threads read it)
        self._constants: tuple[float, tuple[tuple[float, float, float, float], ...]] = \
            (0.0, ())

    def __getstate__(self) -> dict:
        state = self.__dict__.copy()
        state["_constants"] = (0.0, ())  # rebuilt at the first thrust()
        return state

    def apply(
        self,
        command: ArrayLike,
        previous: ArrayLike | None = None,
        dt: float | None = None,
        efficiency: ArrayLike | None = None,
    ) -> ActuatorOutput:
        """Apply the actuator model to a command.

        Parameters
        ----------
        command
            Commanded thrust per thruster [N] (n,).
        previous
            Thrust applied over the previous control step [N] (n,); the rate limit acts
            against it. ``None`` (the first step) applies no rate limit.
        dt
            Control period [s], needed with ``previous`` when a thruster has a rate limit.
        efficiency
            d_i in [0, 1] (n,); ``None`` means all ones.

        Returns
        -------
        ActuatorOutput
        """
        command = as_finite_array("command", command, (self.n,))
        if previous is not None:
            previous = as_finite_array("previous", previous, (self.n,))
            if dt is None and np.isfinite(self.rate_limits).any():
                raise TypeError("ActuatorModel.apply: dt is required with previous when a "
                                "thruster has a rate limit")
        if dt is not None:
            dt = check_positive("dt", dt)
        d = np.ones(self.n) if efficiency is None else check_efficiency(efficiency, self.n)
        return self.apply_checked(command, previous, dt, d)

    def apply_checked(
        self,
        command: NDArray[np.float64],
        previous: NDArray[np.float64] | None,
        dt: float | None,
        efficiency: NDArray[np.float64],
    ) -> ActuatorOutput:
        """:meth:`apply` for arguments already checked (finite, right shapes, ``d`` in [0, 1]).

        The closed loop calls this every control step with values it has validated.
        """
        thrust = np.minimum(np.maximum(command, self.lower), self.upper)
        saturated = (command < self.lower) | (command > self.upper)
        in_dead_zone = inside_dead_zone(thrust, self.dead_zones)
        if in_dead_zone.any():
            thrust = np.where(in_dead_zone, 0.0, thrust)
        rate_limited = np.zeros(self.n, dtype=bool)
        if previous is not None and dt is not None and self._has_rate_limits:
            max_step = self.rate_limits * dt
            step = thrust - previous
            rate_limited = np.abs(step) > max_step
            if rate_limited.any():
                thrust = np.where(rate_limited,
                                  previous + np.minimum(np.maximum(step, -max_step), max_step),
                                  thrust)
        return ActuatorOutput(
            command=command,
            thrust=thrust,
            effective=efficiency * thrust,
            saturated=saturated,
            in_dead_zone=in_dead_zone,
            rate_limited=rate_limited,
        )

    def thrust(self, command: NDArray[np.float64], previous: NDArray[np.float64],
               dt: float) -> NDArray[np.float64]:
        """The thrust :meth:`apply_checked` produces (n,) [N], without the other fields.

        The same arithmetic thruster by thruster on floats (the closed loop calls this every
        control step): saturation, dead zone, rate limit against ``previous`` over ``dt``.
        Arguments as for :meth:`apply_checked`, already checked; ``previous`` is required.
        """
        span, constants = self._constants
        if span != dt:
            reach = (self.rate_limits * dt).tolist() if self._has_rate_limits \
                else [math.inf] * self.n
            constants = tuple(zip(self.lower.tolist(), self.upper.tolist(),
                                  self.dead_zones.tolist(), reach, strict=True))
            self._constants = (dt, constants)
        produced = []
        for f, p, (low, high, zone, reach) in zip(command.tolist(), previous.tolist(),
                                                   constants, strict=True):
            f = min(max(f, low), high)
            if zone and abs(f) < zone and f != 0.0:
                f = 0.0
            step = f - p
            if abs(step) > reach:
                f = p + min(max(step, -reach), reach)
            produced.append(f)
        return np.array(produced)
