"""The common form of every planar dynamics model: ``M nu_dot + n(nu) = tau``."""

from __future__ import annotations

from abc import ABC, abstractmethod

import numpy as np
from numpy.typing import ArrayLike, NDArray

from varact._validation import as_finite_array

__all__ = ["Dynamics", "has_float_twin", "velocity_of"]


def velocity_of(state: ArrayLike) -> NDArray[np.float64]:
    """Return the body velocity (u, v, r) of a state [x, y, theta_m, u, v, r] (or of (u, v, r))."""
    array = np.asarray(state, dtype=float)
    if array.shape == (6,):
        return array[3:6]
    if array.shape == (3,):
        return array
    return as_finite_array("state", state, (6,))[3:6]


def has_float_twin(dynamics: object, array_method: str, float_method: str) -> bool:
    """Whether the class that defines ``array_method`` also defines its float twin.

    The float twins (``bias_terms(u, v, r)`` of ``bias(nu)``, ...) are the same arithmetic on
    Python floats, for the per-step paths. A subclass that overrides ``bias`` but not
    ``bias_terms`` must not get its parent's floats: it is called through ``bias``.
    """
    for cls in type(dynamics).__mro__:
        if array_method in cls.__dict__:
            return float_method in cls.__dict__
    return False


class Dynamics(ABC):
    """Planar rigid-body dynamics ``M nu_dot + n(nu) = tau`` in the body frame.

    ``nu = (u, v, r)`` is the body velocity [m/s, m/s, rad/s] and ``tau = (X, Y, N)`` the
    generalised force of the thrusters [N, N, N m]. Subclasses define the constant inertia
    matrix ``M`` (rigid body plus added mass) and the bias ``n(nu)`` (Coriolis, centripetal
    and damping terms).

    Optionally, a model also gives float twins of its array methods, ``bias_terms(u, v, r)``
    and (for currents) ``rigid_body_bias_terms`` / ``fluid_bias_terms``, each returning three
    floats; the plant's derivative (:class:`~varact.plant.derivative.PlanarDerivative`) then
    uses them, as NumPy's per-call cost is larger than the arithmetic on three values. A twin
    is used only when the class that defines the array method defines the twin too (a
    subclass that overrides ``bias`` alone is called through ``bias``).
    """

    #: inertia matrix, including added mass (3 x 3) [kg, kg, kg m^2]
    M: NDArray[np.float64]
    #: its inverse
    M_inv: NDArray[np.float64]

    def _set_inertia(self, M: NDArray[np.float64]) -> None:
        self.M = np.array(M, dtype=float)
        self.M_inv = np.linalg.inv(self.M)
        self.M.setflags(write=False)
        self.M_inv.setflags(write=False)

    @abstractmethod
    def bias(self, state: ArrayLike) -> NDArray[np.float64]:
        """Return ``n(nu)`` [N, N, N m] for a state [x, y, theta_m, u, v, r] (or (u, v, r))."""

    @abstractmethod
    def bias_jacobian(self, state: ArrayLike) -> NDArray[np.float64]:
        """Return ``d n / d(u, v, r)`` (3 x 3) at ``state``."""

    def accelerations(self, state: ArrayLike, tau: ArrayLike) -> NDArray[np.float64]:
        """Return the body accelerations ``M^-1 (tau - n(nu))`` [m/s^2, m/s^2, rad/s^2]."""
        return self.M_inv @ (np.asarray(tau, dtype=float) - self.bias(state))

    #: added-mass matrix ``M_A`` (3 x 3), part of ``M``; ``None`` when the model does not
    #: separate its rigid-body and fluid terms (then it cannot be run in a current)
    added_mass_matrix: NDArray[np.float64] | None = None

    @property
    def supports_current(self) -> bool:
        """Whether the model separates rigid-body and fluid terms, as a current needs."""
        return self.added_mass_matrix is not None

    def rigid_body_bias(self, nu: NDArray[np.float64]) -> NDArray[np.float64]:
        """Return the rigid-body Coriolis part of ``n`` at the velocity over ground ``nu``."""
        raise NotImplementedError(f"{type(self).__name__} does not separate rigid-body terms")

    def rigid_body_bias_jacobian(self, nu: NDArray[np.float64]) -> NDArray[np.float64]:
        """Return ``d rigid_body_bias / d nu`` (3 x 3)."""
        raise NotImplementedError(f"{type(self).__name__} does not separate rigid-body terms")

    def fluid_bias(self, nu_r: NDArray[np.float64]) -> NDArray[np.float64]:
        """Return the fluid part of ``n`` (added-mass Coriolis, damping) at relative velocity."""
        raise NotImplementedError(f"{type(self).__name__} does not separate fluid terms")

    def bias_in_current(
        self, state: ArrayLike, nu_c: NDArray[np.float64], nu_c_dot: NDArray[np.float64]
    ) -> NDArray[np.float64]:
        """Return the bias in a current, Fossen's relative-velocity form [N, N, N m].

        ``M_RB nu_dot + C_RB(nu) nu + M_A nu_r_dot + C_A(nu_r) nu_r + D(nu_r) nu_r = tau`` with
        ``nu_r = nu - nu_c`` gives ``M nu_dot + n_c = tau`` where
        ``n_c = C_RB(nu) nu + [C_A(nu_r) nu_r + D(nu_r) nu_r] - M_A nu_c_dot``.
        ``nu_c`` (3,) is the body-frame current [m/s, m/s, 0] and ``nu_c_dot`` its rate
        [m/s^2, m/s^2, 0] (see :func:`varact.plant.current.body_current`).
        """
        if self.added_mass_matrix is None:
            raise NotImplementedError(f"{type(self).__name__} cannot be run in a current")
        nu = np.asarray(velocity_of(state), dtype=float)
        return (self.rigid_body_bias(nu) + self.fluid_bias(nu - nu_c)
                - self.added_mass_matrix @ nu_c_dot)

    def accelerations_in_current(
        self, state: ArrayLike, tau: ArrayLike, nu_c: NDArray[np.float64],
        nu_c_dot: NDArray[np.float64],
    ) -> NDArray[np.float64]:
        """Return ``M^-1 (tau - n_c)`` [m/s^2, m/s^2, rad/s^2]; see :meth:`bias_in_current`."""
        return self.M_inv @ (np.asarray(tau, dtype=float)
                             - self.bias_in_current(state, nu_c, nu_c_dot))

    @property
    def has_preferential_direction(self) -> bool:
        """Whether sway is harder than surge (needed by law C'); see subclasses."""
        return False
