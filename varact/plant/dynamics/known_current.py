"""A dynamics model that knows the current: the feed-forward of a known current.

The guidance laws work on the velocity over ground (the state's ``u, v``), so their kinematics
need no change in a current; what changes is the force needed for a wanted acceleration.
Giving the controller this model (its ``bias`` is the bias in the current) makes the allocation
ask for exactly the forces the plant needs, so the closed loop has the still-water error
dynamics and the steady cross-track error of a law that converges in still water vanishes.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from varact._validation import as_finite_array
from varact.errors import ValidationError
from varact.plant.current import CurrentField, body_current
from varact.plant.dynamics.base import Dynamics

__all__ = ["KnownCurrentModel"]


class KnownCurrentModel(Dynamics):
    """``dynamics`` with the bias of a known, steady and uniform current.

    ``bias(state) = C_RB(nu) nu + n_fluid(nu - nu_c) - M_A nu_c_dot`` with the body-frame
    current ``nu_c = (R(theta)^T V_c, 0)`` and ``nu_c_dot = (r v_c, -r u_c, 0)``, so ``bias``
    needs the full state ``[x, y, theta_m, u, v, r]``. ``M``, the rigid-body and fluid parts are
    those of ``dynamics``; as a plant with its own ``current=`` it therefore simulates that
    current, not the known one (a wrong belief can be studied).

    Parameters
    ----------
    dynamics
        A model that separates rigid-body and fluid terms (``supports_current``).
    current
        The known current; steady and uniform (a :class:`~varact.plant.ConstantCurrent`).
    """

    def __init__(self, dynamics: Dynamics, current: CurrentField):
        if not isinstance(dynamics, Dynamics) or not dynamics.supports_current:
            raise ValidationError("dynamics", "a Dynamics model with supports_current",
                                  repr(dynamics))
        if not isinstance(current, CurrentField) or not current.is_steady_uniform:
            raise ValidationError("current", "a steady, uniform current (ConstantCurrent)",
                                  repr(current), "Time-varying or spatial fields have no "
                                  "feed-forward model yet.")
        self.inner = dynamics
        self.current = current
        self._set_inertia(dynamics.M)
        self.added_mass_matrix = dynamics.added_mass_matrix

    @property
    def has_preferential_direction(self) -> bool:
        """That of the inner model."""
        return self.inner.has_preferential_direction

    def rigid_body_bias(self, nu: NDArray[np.float64]) -> NDArray[np.float64]:
        """The inner model's rigid-body part."""
        return self.inner.rigid_body_bias(nu)

    def rigid_body_bias_jacobian(self, nu: NDArray[np.float64]) -> NDArray[np.float64]:
        """The inner model's rigid-body Jacobian."""
        return self.inner.rigid_body_bias_jacobian(nu)

    def fluid_bias(self, nu_r: NDArray[np.float64]) -> NDArray[np.float64]:
        """The inner model's fluid part."""
        return self.inner.fluid_bias(nu_r)

    def _state(self, state: ArrayLike) -> NDArray[np.float64]:
        return as_finite_array("state (the full [x, y, theta_m, u, v, r])", state, (6,))

    def bias(self, state: ArrayLike) -> NDArray[np.float64]:
        """Return the bias in the known current [N, N, N m]."""
        state = self._state(state)
        nu_c, nu_c_dot = body_current(self.current, 0.0, state)
        return self.inner.bias_in_current(state, nu_c, nu_c_dot)

    def bias_jacobian(self, state: ArrayLike) -> NDArray[np.float64]:
        """Return ``d bias / d(u, v, r)`` at ``state`` (the current held at the heading)."""
        state = self._state(state)
        nu = state[3:6]
        nu_c, _ = body_current(self.current, 0.0, state)
        nu_r = nu - nu_c
        inner = self.inner
        jacobian = (inner.rigid_body_bias_jacobian(nu) + inner.bias_jacobian(nu_r)
                    - inner.rigid_body_bias_jacobian(nu_r))
        # nu_c_dot = (r v_c, -r u_c, 0) depends on r
        jacobian[:, 2] -= self.added_mass_matrix @ np.array([nu_c[1], -nu_c[0], 0.0])
        return jacobian

    def bias_heading_derivative(self, state: ArrayLike) -> NDArray[np.float64]:
        """Return ``d bias / d theta_m`` at fixed ``(u, v, r)`` [N/rad, N/rad, N m/rad].

        The current turns in the body frame with the heading: ``d nu_c / d theta =
        (v_c, -u_c, 0)`` and ``d nu_c_dot / d theta = (-r u_c, -r v_c, 0)``. Along the motion
        ``d bias / dt = bias_jacobian @ nu_dot + bias_heading_derivative * r``.
        """
        state = self._state(state)
        nu = state[3:6]
        nu_c, _ = body_current(self.current, 0.0, state)
        nu_r = nu - nu_c
        u_c, v_c, r = nu_c[0], nu_c[1], nu[2]
        fluid_jacobian = (self.inner.bias_jacobian(nu_r)
                          - self.inner.rigid_body_bias_jacobian(nu_r))
        return (-fluid_jacobian @ np.array([v_c, -u_c, 0.0])
                - self.added_mass_matrix @ np.array([-r * u_c, -r * v_c, 0.0]))

    def __repr__(self) -> str:
        return f"KnownCurrentModel({self.inner!r}, {self.current!r})"
