"""The plant's state derivative on Python floats: the hot path of every simulated step.

A closed-loop run evaluates the derivative of the six-state planar model four times per
control step (RK4). On a 6-vector, NumPy's per-call overhead is larger than the arithmetic, so
:class:`PlanarDerivative` does the same arithmetic as the general form
``[R(theta) (u, v), r, M^-1 (tau - n)]`` on floats:

- ``tau = A' (d * f)`` (plus a disturbance) is formed with NumPy, once per value of ``d`` and
  ``f`` (the loop holds ``f`` over a control step, and ``d`` is piecewise constant);
- the bias comes from the dynamics model's ``bias_terms(u, v, r)`` (and
  ``rigid_body_bias_terms`` / ``fluid_bias_terms`` in a current), the float twins of its
  array methods; a model without them (a user's own ``Dynamics``) is called through its
  array methods, exactly as before;
- ``M^-1 (tau - n)`` and the kinematics are written out. The products are summed left to
  right, which can differ from NumPy's matrix product in the last bit.

:meth:`varact.plant.Vehicle.derivative` is this computation on arrays, so every user of the
plant (the closed loop, ``Vehicle.step``, python-control) integrates the same model.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from varact.plant.current import ConstantCurrent, body_current
from varact.plant.dynamics.base import Dynamics, has_float_twin

__all__ = ["PlanarDerivative"]

Floats = tuple[float, ...]


def _rows(matrix: NDArray[np.float64]) -> tuple[tuple[float, ...], ...]:
    return tuple(tuple(float(value) for value in row) for row in np.asarray(matrix))


def _uses_base(dynamics: Dynamics, name: str) -> bool:
    """Whether ``name`` is :class:`Dynamics`' own implementation (not overridden)."""
    return getattr(type(dynamics), name) is getattr(Dynamics, name)


class PlanarDerivative:
    """``x_dot = f(t, x, tau)`` of a vehicle, on floats.

    Parameters
    ----------
    vehicle
        A :class:`~varact.plant.Vehicle` (its geometry, dynamics, current and disturbance
        are read once; a vehicle does not change after construction).
    """

    def __init__(self, vehicle) -> None:
        self._setup(vehicle.dynamics, vehicle.geometry, vehicle.current, vehicle.disturbance)

    @classmethod
    def of_model(cls, dynamics: Dynamics, current: Any = None) -> PlanarDerivative:
        """The derivative of a dynamics model alone, in ``current`` (None: still water).

        No thrusters and no disturbance: ``tau`` is handed to the call as it is (what a model
        predicting the vehicle with a known command needs, e.g. the current observer).
        :meth:`tau` is not available on it.
        """
        derivative = cls.__new__(cls)
        derivative._setup(dynamics, None, current, None)
        return derivative

    def _setup(self, dynamics: Dynamics, geometry: Any, current: Any, disturbance: Any) -> None:
        self.dynamics = dynamics
        self.geometry = geometry
        self.current = current
        self.disturbance = disturbance
        self._m_inv = _rows(dynamics.M_inv)
        self._bias = None
        if has_float_twin(dynamics, "bias", "bias_terms") \
                and _uses_base(dynamics, "accelerations"):
            self._bias = dynamics.bias_terms
        self._rigid = self._fluid = None
        self._added_mass = None
        if self.current is not None \
                and has_float_twin(dynamics, "rigid_body_bias", "rigid_body_bias_terms") \
                and has_float_twin(dynamics, "fluid_bias", "fluid_bias_terms") \
                and _uses_base(dynamics, "bias_in_current") \
                and _uses_base(dynamics, "accelerations_in_current"):
            self._rigid = dynamics.rigid_body_bias_terms
            self._fluid = dynamics.fluid_bias_terms
            self._added_mass = _rows(dynamics.added_mass_matrix)
        self._constant_current = None
        if isinstance(self.current, ConstantCurrent):
            vx, vy = self.current.velocity(0.0, np.zeros(2))
            self._constant_current = (float(vx), float(vy))

    def tau(self, efficiency: NDArray[np.float64], forces: NDArray[np.float64]) -> Floats:
        """The thrusters' generalised force ``A' (d * f)`` [N, N, N m] as three floats."""
        return tuple((self.geometry @ (efficiency * forces)).tolist())

    def __call__(self, t: float, x: Sequence[float], tau: Floats) -> Floats:
        """Return ``x_dot`` (six floats) at time ``t`` [s] and state ``x`` (six floats).

        ``tau`` is the thrusters' force (three floats, efficiencies applied, from
        :meth:`tau`); the disturbance is added here.
        """
        _, _, theta, u, v, r = x
        c, s = math.cos(theta), math.sin(theta)
        tau_x, tau_y, tau_n = tau
        if self.disturbance is not None:
            extra = self.disturbance.force(t, np.array(x, dtype=float))
            tau_x, tau_y, tau_n = tau_x + float(extra[0]), tau_y + float(extra[1]), \
                tau_n + float(extra[2])
        if self.current is None:
            bias = self._bias
            if bias is None:
                nu_dot = self.dynamics.accelerations(np.array(x, dtype=float),
                                                     np.array([tau_x, tau_y, tau_n]))
                return (c * u - s * v, s * u + c * v, r, *nu_dot.tolist())
            n_u, n_v, n_r = bias(u, v, r)
        else:
            if self._rigid is None:
                state = np.array(x, dtype=float)
                nu_c, nu_c_dot = body_current(self.current, t, state)
                nu_dot = self.dynamics.accelerations_in_current(
                    state, np.array([tau_x, tau_y, tau_n]), nu_c, nu_c_dot)
                return (c * u - s * v, s * u + c * v, r, *nu_dot.tolist())
            n_u, n_v, n_r = self._bias_in_current(t, x, c, s)
        e_u, e_v, e_r = tau_x - n_u, tau_y - n_v, tau_n - n_r
        (a0, a1, a2), (b0, b1, b2), (c0, c1, c2) = self._m_inv
        return (c * u - s * v, s * u + c * v, r,
                a0 * e_u + a1 * e_v + a2 * e_r,
                b0 * e_u + b1 * e_v + b2 * e_r,
                c0 * e_u + c1 * e_v + c2 * e_r)

    def _bias_in_current(self, t: float, x: Sequence[float], c: float, s: float
                         ) -> tuple[float, float, float]:
        """Fossen's relative-velocity bias (:meth:`Dynamics.bias_in_current`) on floats."""
        px, py, _, u, v, r = x
        if self._constant_current is not None:
            vx, vy = self._constant_current
        else:
            vx, vy = self.current.velocity(t, np.array([px, py])).tolist()
        u_c = c * vx + s * vy
        v_c = -s * vx + c * vy
        if self.current.is_steady_uniform:
            ax = ay = 0.0
        else:
            ground = np.array([c * u - s * v, s * u + c * v])
            ax, ay = self.current.rate(t, np.array([px, py]), ground).tolist()
        w_u = r * v_c + c * ax + s * ay  # nu_c_dot (its yaw entry is zero)
        w_v = -r * u_c - s * ax + c * ay
        rigid = self._rigid(u, v, r)  # type: ignore[misc]
        fluid = self._fluid(u - u_c, v - v_c, r - 0.0)  # type: ignore[misc]
        (m0, m1, _), (n0, n1, _), (k0, k1, _) = self._added_mass  # type: ignore[misc]
        return (rigid[0] + fluid[0] - (m0 * w_u + m1 * w_v),
                rigid[1] + fluid[1] - (n0 * w_u + n1 * w_v),
                rigid[2] + fluid[2] - (k0 * w_u + k1 * w_v))
