"""The AUV model of Lapierre and Soetanto (2007), as used in the source report (eq. 25)."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from varact._validation import as_finite_float, check_positive
from varact.errors import ValidationError
from varact.plant.dynamics.base import Dynamics, velocity_of

__all__ = ["LapierreAUV"]


class LapierreAUV(Dynamics):
    """Surge-sway-yaw AUV with quadratic and speed-dependent hydrodynamic damping.

    Equations (SI)::

        m_u u_dot + d_u                = F_u
        m_v v_dot + m_ur u r + d_v     = F_v
        m_r r_dot + d_r                = Gamma

        d_u = -X_uu u|u| - X_vv v^2
        d_v = -Y_v u v - Y_vv v|v|
        d_r = -N_v u v - N_vv v|v| - N_r u r

    with ``m_u = m - X_udot``, ``m_v = m - Y_vdot``, ``m_r = I_z - N_rdot`` and
    ``m_ur = m - Y_r``. The report wrote ``u^2`` in ``d_u``, which pushes the vehicle forward
    when it goes astern; ``u|u|`` is used here so that drag always opposes motion.

    Parameters
    ----------
    mass, inertia
        m [kg] and I_z [kg m^2].
    X_udot, Y_vdot, N_rdot
        Added-mass derivatives [kg, kg, kg m^2] (negative).
    X_uu, X_vv, Y_v, Y_vv, N_v, N_vv, N_r, Y_r
        Hydrodynamic derivatives (defaults from reference-data.md, Lapierre & Soetanto 2007):
        X_uu, X_vv, Y_v, Y_vv [kg/m]; N_v, N_vv, Y_r [kg]; N_r [kg m].
    cross_terms
        Add the standard rigid-body/added-mass cross terms of a 3-DOF model that the paper
        leaves out: ``-m_v v r`` in surge and the Munk moment ``(m_v - m_u) u v`` in yaw
        (both on the ``n`` side). Off by default, to match the paper.
    """

    def __init__(
        self,
        mass: float = 2234.0,
        inertia: float = 2000.0,
        X_udot: float = -142.0,
        Y_vdot: float = -1715.0,
        N_rdot: float = -1350.0,
        X_uu: float = -35.0,
        X_vv: float = -128.0,
        Y_v: float = -346.0,
        Y_vv: float = -667.0,
        N_v: float = -686.0,
        N_vv: float = 443.0,
        N_r: float = -1427.0,
        Y_r: float = 435.0,
        cross_terms: bool = False,
    ):
        self.mass = check_positive("mass", mass)
        self.inertia = check_positive("inertia", inertia)
        self.X_udot = as_finite_float("X_udot", X_udot)
        self.Y_vdot = as_finite_float("Y_vdot", Y_vdot)
        self.N_rdot = as_finite_float("N_rdot", N_rdot)
        self.X_uu = as_finite_float("X_uu", X_uu)
        self.X_vv = as_finite_float("X_vv", X_vv)
        self.Y_v = as_finite_float("Y_v", Y_v)
        self.Y_vv = as_finite_float("Y_vv", Y_vv)
        self.N_v = as_finite_float("N_v", N_v)
        self.N_vv = as_finite_float("N_vv", N_vv)
        self.N_r = as_finite_float("N_r", N_r)
        self.Y_r = as_finite_float("Y_r", Y_r)
        for name in ("X_uu", "Y_v", "Y_vv", "N_r"):
            value = getattr(self, name)
            if value > 0:
                raise ValidationError(
                    name, "a derivative <= 0 (the tabulated sign: it damps motion)", value,
                    f"This model uses the tabulated sign convention, where damping "
                    f"derivatives are negative ({name} = {-value:g}, say); a positive "
                    f"{name} pushes the vehicle along its motion (anti-damping).")
        self.cross_terms = bool(cross_terms)
        self.m_u = self.mass - self.X_udot
        self.m_v = self.mass - self.Y_vdot
        self.m_r = self.inertia - self.N_rdot
        self.m_ur = self.mass - self.Y_r
        for name, value in (("m_u = mass - X_udot", self.m_u), ("m_v = mass - Y_vdot", self.m_v),
                            ("m_r = inertia - N_rdot", self.m_r)):
            if value <= 0:
                raise ValidationError(name, "a positive effective inertia", value,
                                      "Added-mass derivatives are normally negative.")
        self._set_inertia(np.diag([self.m_u, self.m_v, self.m_r]))
        self.added_mass_matrix = np.diag([-self.X_udot, -self.Y_vdot, -self.N_rdot])

    @property
    def has_preferential_direction(self) -> bool:
        """``m_ur / m_v < 1``: turning slows the vehicle rather than making it slip sideways."""
        return self.m_ur / self.m_v < 1.0

    def bias(self, state: ArrayLike) -> NDArray[np.float64]:
        """Return ``n = (d_u, d_v + m_ur u r, d_r)`` (plus the cross terms when enabled)."""
        u, v, r = velocity_of(state)
        return np.array(self.bias_terms(u, v, r))

    def bias_terms(self, u: float, v: float, r: float) -> tuple[float, float, float]:
        """``n`` at ``nu = (u, v, r)`` on floats (:meth:`bias` is this, as an array)."""
        n_u = -self.X_uu * u * abs(u) - self.X_vv * v * v
        n_v = -self.Y_v * u * v - self.Y_vv * v * abs(v) + self.m_ur * u * r
        n_r = -self.N_v * u * v - self.N_vv * v * abs(v) - self.N_r * u * r
        if self.cross_terms:
            n_u -= self.m_v * v * r
            n_r += (self.m_v - self.m_u) * u * v
        return (n_u, n_v, n_r)

    def rigid_body_bias_terms(self, u: float, v: float, r: float
                              ) -> tuple[float, float, float]:
        """:meth:`rigid_body_bias` on floats."""
        n_u = -self.mass * v * r if self.cross_terms else 0.0
        return (n_u, self.mass * u * r, 0.0)

    def fluid_bias_terms(self, u: float, v: float, r: float) -> tuple[float, float, float]:
        """:meth:`fluid_bias` at ``nu_r = (u, v, r)`` on floats."""
        n_u = -self.X_uu * u * abs(u) - self.X_vv * v * v
        n_v = -self.Y_v * u * v - self.Y_vv * v * abs(v) - self.Y_r * u * r
        n_r = -self.N_v * u * v - self.N_vv * v * abs(v) - self.N_r * u * r
        if self.cross_terms:
            n_u += self.Y_vdot * v * r
            n_r += (self.m_v - self.m_u) * u * v
        return (n_u, n_v, n_r)

    def rigid_body_bias(self, nu: NDArray[np.float64]) -> NDArray[np.float64]:
        """Return the rigid-body Coriolis part of ``n``: ``(-m v r, m u r, 0)``.

        ``-m v r`` only with ``cross_terms`` (the paper leaves it out).
        """
        u, v, r = nu
        return np.array(self.rigid_body_bias_terms(u, v, r))

    def rigid_body_bias_jacobian(self, nu: NDArray[np.float64]) -> NDArray[np.float64]:
        """Return ``d rigid_body_bias / d nu``."""
        u, v, r = nu
        m = self.mass
        first = [0.0, -m * r, -m * v] if self.cross_terms else [0.0, 0.0, 0.0]
        return np.array([first, [m * r, 0.0, m * u], [0.0, 0.0, 0.0]])

    def fluid_bias(self, nu_r: NDArray[np.float64]) -> NDArray[np.float64]:
        """Return the fluid part of ``n`` at the relative velocity ``nu_r``.

        Damping, the ``-Y_r u r`` part of ``m_ur u r`` and, with ``cross_terms``, the
        added-mass terms ``Y_vdot v r`` (surge) and ``(X_udot - Y_vdot) u v`` (Munk moment).
        With ``nu_r = nu``, ``rigid_body_bias + fluid_bias`` is :meth:`bias`.
        """
        u, v, r = nu_r
        return np.array(self.fluid_bias_terms(u, v, r))

    def bias_jacobian(self, state: ArrayLike) -> NDArray[np.float64]:
        """Return ``d n / d(u, v, r)``."""
        u, v, r = velocity_of(state)
        jacobian = np.array([
            [-2.0 * self.X_uu * abs(u), -2.0 * self.X_vv * v, 0.0],
            [-self.Y_v * v + self.m_ur * r, -self.Y_v * u - 2.0 * self.Y_vv * abs(v),
             self.m_ur * u],
            [-self.N_v * v - self.N_r * r, -self.N_v * u - 2.0 * self.N_vv * abs(v),
             -self.N_r * u],
        ])
        if self.cross_terms:
            jacobian[0, 1] -= self.m_v * r
            jacobian[0, 2] -= self.m_v * v
            jacobian[2, 0] += (self.m_v - self.m_u) * v
            jacobian[2, 1] += (self.m_v - self.m_u) * u
        return jacobian

    def __repr__(self) -> str:
        return (f"LapierreAUV(m_u={self.m_u:g}, m_v={self.m_v:g}, m_r={self.m_r:g}, "
                f"m_ur={self.m_ur:g}, cross_terms={self.cross_terms})")
