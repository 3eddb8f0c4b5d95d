"""Frictionless planar rigid body (the source report's eq. 9)."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from varact._validation import check_positive
from varact.plant.dynamics.base import Dynamics, velocity_of

__all__ = ["RigidBody"]


class RigidBody(Dynamics):
    """A rigid body in the plane with no fluid forces.

    ``M = diag(m, m, J)`` and ``n(nu) = (-m r v, m r u, 0)``: only the Coriolis terms of a
    rotating body frame. Kinetic energy and the inertial velocity are conserved with no force.

    Parameters
    ----------
    mass
        Mass m [kg], > 0.
    inertia
        Moment of inertia J about the vertical axis [kg m^2], > 0.
    """

    def __init__(self, mass: float = 1.0, inertia: float = 1.0):
        self.mass = check_positive("mass", mass)
        self.inertia = check_positive("inertia", inertia)
        self._set_inertia(np.diag([self.mass, self.mass, self.inertia]))
        self.added_mass_matrix = np.zeros((3, 3))

    def bias(self, state: ArrayLike) -> NDArray[np.float64]:
        """Return ``(-m r v, m r u, 0)``."""
        u, v, r = velocity_of(state)
        m = self.mass
        return np.array([-m * r * v, m * r * u, 0.0])

    def bias_terms(self, u: float, v: float, r: float) -> tuple[float, float, float]:
        """:meth:`bias` at ``nu = (u, v, r)`` on floats (the same arithmetic)."""
        m = self.mass
        return (-m * r * v, m * r * u, 0.0)

    rigid_body_bias_terms = bias_terms

    def fluid_bias_terms(self, u: float, v: float, r: float) -> tuple[float, float, float]:
        """:meth:`fluid_bias` on floats: zero."""
        return (0.0, 0.0, 0.0)

    def rigid_body_bias(self, nu: NDArray[np.float64]) -> NDArray[np.float64]:
        """Return ``(-m r v, m r u, 0)``: all of ``n`` is rigid-body."""
        return self.bias(nu)

    def rigid_body_bias_jacobian(self, nu: NDArray[np.float64]) -> NDArray[np.float64]:
        """Return ``d rigid_body_bias / d nu``: the whole :meth:`bias_jacobian`."""
        return self.bias_jacobian(nu)

    def fluid_bias(self, nu_r: NDArray[np.float64]) -> NDArray[np.float64]:
        """Return zero: no fluid forces, so a current has no effect on this body.

        The state holds the velocity over ground, so the kinematics do not see the current
        either: a frictionless body moves exactly as in still water.
        """
        return np.zeros(3)

    def bias_jacobian(self, state: ArrayLike) -> NDArray[np.float64]:
        """Return ``d n / d(u, v, r)``."""
        u, v, r = velocity_of(state)
        m = self.mass
        return np.array([[0.0, -m * r, -m * v], [m * r, 0.0, m * u], [0.0, 0.0, 0.0]])

    def __repr__(self) -> str:
        return f"RigidBody(mass={self.mass!r}, inertia={self.inertia!r})"
