"""The common form of every planar dynamics model: ``M nu_dot + n(nu) = tau``."""

from __future__ import annotations

from abc import ABC, abstractmethod

import numpy as np
from numpy.typing import ArrayLike, NDArray

from varact._validation import as_finite_array

__all__ = ["Dynamics", "velocity_of"]


def velocity_of(state: ArrayLike) -> NDArray[np.float64]:
    """Return the body velocity (u, v, r) of a state [x, y, theta_m, u, v, r] (or of (u, v, r))."""
    array = np.asarray(state, dtype=float)
    if array.shape == (6,):
        return array[3:6]
    if array.shape == (3,):
        return array
    return as_finite_array("state", state, (6,))[3:6]


class Dynamics(ABC):
    """Planar rigid-body dynamics ``M nu_dot + n(nu) = tau`` in the body frame.

    ``nu = (u, v, r)`` is the body velocity [m/s, m/s, rad/s] and ``tau = (X, Y, N)`` the
    generalised force of the thrusters [N, N, N m]. Subclasses define the constant inertia
    matrix ``M`` (rigid body plus added mass) and the bias ``n(nu)`` (Coriolis, centripetal
    and damping terms).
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

    @property
    def has_preferential_direction(self) -> bool:
        """Whether sway is harder than surge (needed by law C'); see subclasses."""
        return False
