"""A general 3-DOF (surge, sway, yaw) marine craft model after Fossen."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from varact._validation import (
    as_finite_array,
    as_finite_float,
    check_positive,
    check_positive_definite,
)
from varact.errors import ValidationError
from varact.plant.dynamics.base import Dynamics, velocity_of

__all__ = ["Fossen3DOF", "coriolis_bias", "coriolis_bias_jacobian", "coriolis_terms"]

Rows = tuple[tuple[float, float, float], ...]


def coriolis_bias(M: NDArray[np.float64], nu: NDArray[np.float64]) -> NDArray[np.float64]:
    """Return ``C(nu) nu`` for a planar body of inertia matrix ``M`` (rigid body or added mass).

    With the linear momentum ``p = M[0:2] nu``, the planar Coriolis-centripetal vector is
    ``(-r p_y, r p_x, u p_y - v p_x)``; for ``M = diag(m11, m22, m33)`` this is
    ``(-m22 v r, m11 u r, (m22 - m11) u v)``.
    """
    u, v, r = nu
    p_x, p_y = M[0] @ nu, M[1] @ nu
    return np.array([-r * p_y, r * p_x, u * p_y - v * p_x])


def coriolis_terms(M: Rows, u: float, v: float, r: float) -> tuple[float, float, float]:
    """:func:`coriolis_bias` on floats, for ``M`` given as three rows of floats."""
    (m00, m01, m02), (m10, m11, m12) = M[0], M[1]
    p_x = m00 * u + m01 * v + m02 * r
    p_y = m10 * u + m11 * v + m12 * r
    return (-r * p_y, r * p_x, u * p_y - v * p_x)


def _rows(matrix: NDArray[np.float64]) -> Rows:
    return tuple((float(a), float(b), float(c)) for a, b, c in matrix)


def _damping_terms(linear: Rows, quadratic: Rows, u: float, v: float, r: float
                   ) -> tuple[float, float, float]:
    """``D_L nu + D_Q (|nu| * nu)`` on floats."""
    qu, qv, qr = abs(u) * u, abs(v) * v, abs(r) * r
    (l0, l1, l2), (q0, q1, q2) = linear, quadratic
    return ((l0[0] * u + l0[1] * v + l0[2] * r) + (q0[0] * qu + q0[1] * qv + q0[2] * qr),
            (l1[0] * u + l1[1] * v + l1[2] * r) + (q1[0] * qu + q1[1] * qv + q1[2] * qr),
            (l2[0] * u + l2[1] * v + l2[2] * r) + (q2[0] * qu + q2[1] * qv + q2[2] * qr))


def coriolis_bias_jacobian(M: NDArray[np.float64], nu: NDArray[np.float64]) -> NDArray:
    """Return ``d (C(nu) nu) / d nu`` (3 x 3) for :func:`coriolis_bias`."""
    u, v, r = nu
    p_x, p_y = M[0] @ nu, M[1] @ nu
    jacobian = np.empty((3, 3))
    jacobian[0] = -r * M[1]
    jacobian[0, 2] -= p_y
    jacobian[1] = r * M[0]
    jacobian[1, 2] += p_x
    jacobian[2] = u * M[1] - v * M[0]
    jacobian[2, 0] += p_y
    jacobian[2, 1] -= p_x
    return jacobian


def _check_damping_diagonal(name: str, matrix: NDArray[np.float64]) -> None:
    """Refuse a negative diagonal entry: it would make anti-damping (energy injection)."""
    diagonal = np.diag(matrix)
    if (diagonal < 0).any():
        i = int(np.flatnonzero(diagonal < 0)[0])
        symbol = ("X_u", "Y_v", "N_r")[i] if name == "linear_damping" else \
            ("X_|u|u", "Y_|v|v", "N_|r|r")[i]
        raise ValidationError(
            f"{name}[{i}][{i}]", "a damping coefficient >= 0 (D is positive for drag)",
            float(diagonal[i]),
            f"Hydrodynamic derivatives are tabulated negative ({symbol} = -4.03, say); the "
            f"damping matrix holds minus the derivative: {name}[{i}][{i}] = -{symbol} = "
            f"{-float(diagonal[i]):g}.")


class Fossen3DOF(Dynamics):
    """Fossen's 3-DOF model ``M nu_dot + C(nu) nu + D(nu) nu = tau``.

    ``M = M_RB + M_A`` with ``M_RB = [[m, 0, 0], [0, m, m x_g], [0, m x_g, I_z]]``;
    ``C(nu) nu`` is the Coriolis-centripetal term of ``M_RB`` and ``M_A`` (see
    :func:`coriolis_bias`); damping is ``D_L nu + D_Q (|nu| * nu)`` (element-wise product).

    Parameters
    ----------
    mass
        m [kg].
    inertia
        I_z about the body origin [kg m^2].
    added_mass
        ``M_A`` (3 x 3), positive: ``-[[X_udot, 0, 0], [0, Y_vdot, Y_rdot], [0, N_vdot, N_rdot]]``.
    linear_damping
        ``D_L`` (3 x 3), positive: ``-[[X_u, 0, 0], [0, Y_v, Y_r], [0, N_v, N_r]]``
        [kg/s, kg m/s, kg m^2/s].
    quadratic_damping
        ``D_Q`` (3 x 3), applied to ``(|u| u, |v| v, |r| r)``, positive for drag.
    x_g
        Longitudinal position of the centre of gravity [m].
    coriolis
        Include ``C(nu) nu`` (on by default).
    """

    def __init__(
        self,
        mass: float,
        inertia: float,
        added_mass: ArrayLike | None = None,
        linear_damping: ArrayLike | None = None,
        quadratic_damping: ArrayLike | None = None,
        x_g: float = 0.0,
        coriolis: bool = True,
    ):
        self.mass = check_positive("mass", mass)
        self.inertia = check_positive("inertia", inertia)
        self.x_g = as_finite_float("x_g", x_g)
        zeros = np.zeros((3, 3))
        self.added_mass = zeros if added_mass is None else as_finite_array(
            "added_mass", added_mass, (3, 3))
        self.linear_damping = zeros if linear_damping is None else as_finite_array(
            "linear_damping", linear_damping, (3, 3))
        self.quadratic_damping = zeros if quadratic_damping is None else as_finite_array(
            "quadratic_damping", quadratic_damping, (3, 3))
        for name, matrix in (("linear_damping", self.linear_damping),
                             ("quadratic_damping", self.quadratic_damping)):
            _check_damping_diagonal(name, matrix)
        self.coriolis = bool(coriolis)
        m = self.mass
        self.rigid_body_mass = np.array(
            [[m, 0.0, 0.0], [0.0, m, m * self.x_g], [0.0, m * self.x_g, self.inertia]])
        total = self.rigid_body_mass + self.added_mass
        check_positive_definite("M = M_RB + added_mass", total, 3)
        self._set_inertia(total)
        # The Coriolis vector uses the symmetric part of M (Fossen's construction).
        self._coriolis_M = 0.5 * (total + total.T)
        self._coriolis_added_mass = 0.5 * (self.added_mass + self.added_mass.T)
        self.added_mass_matrix = self.added_mass
        # the same matrices as rows of floats, for the *_terms methods (the plant's hot path)
        self._linear_rows = _rows(self.linear_damping)
        self._quadratic_rows = _rows(self.quadratic_damping)
        self._coriolis_rows = _rows(self._coriolis_M)
        self._coriolis_momentum_rows = (self._coriolis_M[0], self._coriolis_M[1])
        self._rigid_rows = _rows(self.rigid_body_mass)
        self._coriolis_added_rows = _rows(self._coriolis_added_mass)

    @property
    def has_preferential_direction(self) -> bool:
        """``m11 < m22``: surge is the easier direction, as for a ship or torpedo."""
        return self.M[0, 0] < self.M[1, 1]

    def bias(self, state: ArrayLike) -> NDArray[np.float64]:
        """Return ``C(nu) nu + D_L nu + D_Q (|nu| * nu)``."""
        nu = np.asarray(velocity_of(state), dtype=float)
        n = self.linear_damping @ nu + self.quadratic_damping @ (np.abs(nu) * nu)
        if self.coriolis:
            n = n + coriolis_bias(self._coriolis_M, nu)
        return n

    def bias_terms(self, u: float, v: float, r: float) -> tuple[float, float, float]:
        """:meth:`bias` at ``nu = (u, v, r)`` on floats."""
        n = _damping_terms(self._linear_rows, self._quadratic_rows, u, v, r)
        if not self.coriolis:
            return n
        c = coriolis_terms(self._coriolis_rows, u, v, r)
        return (n[0] + c[0], n[1] + c[1], n[2] + c[2])

    def rigid_body_bias_terms(self, u: float, v: float, r: float
                              ) -> tuple[float, float, float]:
        """:meth:`rigid_body_bias` on floats."""
        if not self.coriolis:
            return (0.0, 0.0, 0.0)
        return coriolis_terms(self._rigid_rows, u, v, r)

    def fluid_bias_terms(self, u: float, v: float, r: float) -> tuple[float, float, float]:
        """:meth:`fluid_bias` at ``nu_r = (u, v, r)`` on floats."""
        n = _damping_terms(self._linear_rows, self._quadratic_rows, u, v, r)
        if not self.coriolis:
            return n
        c = coriolis_terms(self._coriolis_added_rows, u, v, r)
        return (n[0] + c[0], n[1] + c[1], n[2] + c[2])

    def rigid_body_bias(self, nu: NDArray[np.float64]) -> NDArray[np.float64]:
        """Return ``C_RB(nu) nu`` (zero when ``coriolis`` is off)."""
        if not self.coriolis:
            return np.zeros(3)
        return coriolis_bias(self.rigid_body_mass, np.asarray(nu, dtype=float))

    def rigid_body_bias_jacobian(self, nu: NDArray[np.float64]) -> NDArray[np.float64]:
        """Return ``d (C_RB(nu) nu) / d nu``."""
        if not self.coriolis:
            return np.zeros((3, 3))
        return coriolis_bias_jacobian(self.rigid_body_mass, np.asarray(nu, dtype=float))

    def fluid_bias(self, nu_r: NDArray[np.float64]) -> NDArray[np.float64]:
        """Return ``C_A(nu_r) nu_r + D_L nu_r + D_Q (|nu_r| * nu_r)``."""
        nu_r = np.asarray(nu_r, dtype=float)
        n = self.linear_damping @ nu_r + self.quadratic_damping @ (np.abs(nu_r) * nu_r)
        if self.coriolis:
            n = n + coriolis_bias(self._coriolis_added_mass, nu_r)
        return n

    def bias_jacobian(self, state: ArrayLike) -> NDArray[np.float64]:
        """Return ``d n / d(u, v, r)``."""
        nu = np.asarray(velocity_of(state), dtype=float)
        jacobian = self.linear_damping + self.quadratic_damping * (2.0 * np.abs(nu))
        if self.coriolis:
            jacobian = jacobian + coriolis_bias_jacobian(self._coriolis_M, nu)
        return jacobian

    def bias_jacobian_rows(self, state: ArrayLike) -> Rows:
        """:meth:`bias_jacobian` as three rows of floats: the same operations, the same bits.

        The element-wise terms on floats, in the order of the array expressions; the two
        momenta ``M[0] @ nu`` and ``M[1] @ nu`` of the Coriolis part stay NumPy dot products
        of the same rows and velocity (``ndarray.dot``, the same BLAS dot as ``@`` on two
        vectors; a dot of three terms may round differently from its sum on floats).
        """
        nu = velocity_of(state)  # a float array
        u, v, r = nu.tolist()
        tu, tv, tr = 2.0 * abs(u), 2.0 * abs(v), 2.0 * abs(r)
        (l0, l1, l2), (q0, q1, q2) = self._linear_rows, self._quadratic_rows
        d0 = (l0[0] + q0[0] * tu, l0[1] + q0[1] * tv, l0[2] + q0[2] * tr)
        d1 = (l1[0] + q1[0] * tu, l1[1] + q1[1] * tv, l1[2] + q1[2] * tr)
        d2 = (l2[0] + q2[0] * tu, l2[1] + q2[1] * tv, l2[2] + q2[2] * tr)
        if not self.coriolis:
            return (d0, d1, d2)
        row_x, row_y = self._coriolis_momentum_rows
        p_x, p_y = float(row_x.dot(nu)), float(row_y.dot(nu))
        (m00, m01, m02), (m10, m11, m12), _ = self._coriolis_rows
        return ((d0[0] + -r * m10, d0[1] + -r * m11, d0[2] + (-r * m12 - p_y)),
                (d1[0] + r * m00, d1[1] + r * m01, d1[2] + (r * m02 + p_x)),
                (d2[0] + (u * m10 - v * m00 + p_y), d2[1] + (u * m11 - v * m01 - p_x),
                 d2[2] + (u * m12 - v * m02)))

    @classmethod
    def supply_vessel(cls, coriolis: bool = False) -> Fossen3DOF:
        """Fossen's offshore supply vessel (L = 76.2 m, m = 6.0e6 kg), low-speed model.

        Non-dimensional (Bis system) inertia and linear damping as published with Fossen's
        Marine Systems Simulator, scaled with m, L and g = 9.81 m/s^2. The inertia matrix
        couples sway and yaw. The published model is linear, for low speed (no Coriolis);
        ``coriolis=True`` adds the Coriolis-centripetal terms of the same inertia for runs
        at speed.
        """
        m, length, g = 6.0e6, 76.2, 9.81
        bis_mass = np.array([[1.1274, 0.0, 0.0], [0.0, 1.8902, -0.0744],
                             [0.0, -0.0744, 0.1278]])
        bis_damping = np.array([[0.0358, 0.0, 0.0], [0.0, 0.1183, -0.0124],
                                [0.0, -0.0041, 0.0308]])
        mass_scale = np.array([[m, m, m * length], [m, m, m * length],
                               [m * length, m * length, m * length**2]])
        w = np.sqrt(g / length)
        damping_scale = mass_scale * w
        total_mass = bis_mass * mass_scale
        inertia = 0.25**2 * m * length**2  # rigid-body part; the rest is added mass
        rigid = np.diag([m, m, inertia])
        return cls(
            mass=m,
            inertia=inertia,
            added_mass=total_mass - rigid,
            linear_damping=bis_damping * damping_scale,
            coriolis=coriolis,
        )

    def __repr__(self) -> str:
        return (f"Fossen3DOF(mass={self.mass:g}, inertia={self.inertia:g}, "
                f"coriolis={self.coriolis})")
