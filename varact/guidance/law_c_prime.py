"""Law C' (report eq. 29, after Lapierre and Soetanto 2007): go forward and turn.

With only colinear working thrusters (forward axis ``rho`` at body angle ``alpha``) the
sideslip cannot be commanded; the course is steered through the yaw instead, with the
second-order law ``psi_dd = delta_dd + k1 (delta_dot - psi_dot) + k0 (delta - psi)``:

- speed along rho: ``u_rho_dot_d = u_ref_dot + k_u (u_ref - u_rho)``,
  ``u_rho = [cos a, sin a] (u, v)``
- course: ``r_dot = theta_c_dd - beta_dd + delta_dd + k1 (delta_dot - psi_dot) + k0 (delta - psi)``

``beta_dd`` is a measurement the dynamics must provide. The thrusters produce no force across
rho, so with ``w = (-sin a, cos a, 0)`` (the left null space of the actuation matrix) the body
accelerations satisfy three linear equations, ``E nu_dot = (u_rho_dot_d, r_dot, -w.n)`` with
``E = [[cos a, sin a, 0], [0, 0, 1], w^T M]``. Differentiating once,
``E nu_dd = (u_rho_dd_d, r_dd, -w^T J_n nu_dot)`` with ``J_n = dn/d(u, v, r)``. When ``w^T M``
has no yaw component (no sway-yaw coupling in M along w), ``u_dot`` and ``v_dot`` do not depend
on ``r_dot``, ``u_dd`` and ``v_dd`` do not depend on ``r_dd``, and ``beta_dd`` is affine in
``r_dot``: ``beta_dd = b0 + b1 r_dot``. The law is then the scalar linear equation
``(1 + b1) r_dot = theta_c_dd - b0 + delta_dd + k1 (delta_dot - psi_dot) + k0 (delta - psi)``,
solved exactly. For the AUV of Lapierre and Soetanto with ``alpha = 0``,
``1 + b1 = 1 - (m_ur / m_v) cos^2 beta``, the factor of the paper: it needs ``m_ur / m_v < 1``
(a preferential direction). For a frictionless symmetric rigid body it is ``sin^2(beta - alpha)``,
zero when moving along the forward axis: C' cannot work there and the law says so.

Enforcing the premise. The prediction of ``beta_dd`` assumes no force across rho. When C' is
entered with weak off-axis thrusters still working (the selector found the lateral authority
too small for law C, but not zero), an allocator would otherwise use them for the yaw task and
push sideways. Given the actuation matrix, :meth:`LawCPrime.tasks` therefore adds the row
``lateral``: ``w^T M nu_dot = -w^T n`` (i.e. ``w^T A f = 0``, no force across rho) at priority 0,
the constraint level above the path. ``hqp`` and ``qp(path="hard")`` hold it as an equality
(it is always attainable by ``f = 0`` within the bounds, and within the rate limits once the
previous command has no lateral part), weighted ``qp`` weighs it ``gamma`` above the path. The
row is left out when no working thruster can push across rho (exactly colinear thrusters): it
would be ``0 = 0``.

Normalised rows. ``speed`` is in m/s^2 and ``course`` in rad/s^2; unit weights would make
their trade-off under saturation depend on the units (feet instead of metres weighs the speed
row ten times more). Each row is weighted by ``1 / scale^2`` with a scale of its own units:
``speed_scale = k_u u_ref`` (the acceleration the speed loop asks for at its largest error, the
whole reference speed, starting from rest) and ``course_scale = k0 pi`` (the yaw acceleration the
course loop asks for at its largest error, pi), so a weighted residual is a fraction of what its
loop asks for at worst, the same in any units. (With ``theta_a`` instead of pi the course would
weigh 1.6 times more for the default gains, and the saturated twin propeller of the
``twin-propeller-cprime`` scenario keeps turning on the spot instead of reaching its circle: the
trade-off must leave the speed C' needs to steer.) ``lateral`` is divided by
``|w^T M|`` (a lateral acceleration) and weighted like ``speed``. The user's ``weights``
multiply these.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from varact._validation import as_finite_float, check_positive
from varact.errors import LawUnavailableError, ValidationError
from varact.guidance._state import (
    PerStepLaw,
    bias_values,
    has_bias_jacobian_rows,
    has_bias_terms,
    unpack_state,
)
from varact.guidance.approach import ApproachAngle, first_rates, second_rate
from varact.guidance.law_c import _check_finite
from varact.guidance.speed import SpeedReference, as_speed_reference
from varact.guidance.tasks import LateralRow, Task, TaskStack, no_lateral_force_task
from varact.guidance.virtual_target import VirtualTarget

__all__ = ["ForwardTurnModel", "LawCPrime", "preferential_direction_factor"]

_YAW_ROW = np.array([[0.0, 0.0, 1.0]])
_YAW_ROW.setflags(write=False)
_PI = math.pi
_TWO_PI = 2.0 * math.pi
#: the per-step path sets the fields of its frozen Task / TaskStack records directly (what
#: Task._unchecked does)
_new = object.__new__
_empty = np.empty


class ForwardTurnModel:
    """The body accelerations of a vehicle that pushes only along ``alpha`` and turns.

    Parameters
    ----------
    dynamics
        Any object with ``M`` (3 x 3), ``bias(state)`` and ``bias_jacobian(state)``
        (:class:`varact.plant.Dynamics`).
    forward_axis
        ``alpha`` [rad], the body angle of the thrust direction.

    Raises
    ------
    LawUnavailableError
        When ``M`` couples the lateral (across-rho) direction with yaw: then ``r_dd`` enters
        ``beta_dd`` and the C' relation is no longer an algebraic equation in ``r_dot``.
    """

    def __init__(self, dynamics: object, forward_axis: float):
        for attribute in ("M", "bias", "bias_jacobian"):
            if not hasattr(dynamics, attribute):
                raise ValidationError("dynamics", "a dynamics model with M, bias(state) and "
                                      "bias_jacobian(state)", dynamics)
        self.dynamics = dynamics
        self.alpha = as_finite_float("forward_axis", forward_axis)
        M = np.asarray(dynamics.M, dtype=float)
        c, s = math.cos(self.alpha), math.sin(self.alpha)
        self.w = np.array([-s, c, 0.0])
        lateral = self.w @ M
        scale = float(np.abs(M).max())
        if abs(lateral[2]) > 1e-9 * scale:
            raise LawUnavailableError(
                f"law C' is unavailable for this model: its inertia matrix couples the lateral "
                f"direction (across the forward axis alpha = {self.alpha:.4g} rad) with yaw "
                f"(w^T M e_r = {lateral[2]:.4g}), so r_ddot enters beta_ddot and the C' course "
                f"law is a differential, not algebraic, equation in r_dot. Use a model with no "
                f"sway-yaw inertia coupling (x_g = 0, no Y_rdot/N_vdot added mass), or refer "
                f"the motion to the point where the coupling vanishes."
            )
        self.lateral_inertia = lateral.copy()
        E = np.array([[c, s, 0.0], [0.0, 0.0, 1.0], lateral])
        if abs(np.linalg.det(E)) <= 1e-12 * scale:
            raise LawUnavailableError(
                "law C' is unavailable for this model: the lateral inertia w^T M is parallel "
                "to the forward axis, so the lateral acceleration is not determined")
        self.E_inv = np.linalg.inv(E)
        self._E_inv = self.E_inv.tolist()
        self._wx, self._wy = -s, c
        self._jacobian_rows = has_bias_jacobian_rows(dynamics)

    def accelerations(self, state: ArrayLike, forward_acceleration: float,
                      forward_jerk: float) -> tuple[NDArray[np.float64], NDArray[np.float64],
                                                    NDArray[np.float64], NDArray[np.float64]]:
        """Body accelerations and their rates as affine functions of ``r_dot``.

        Returns
        -------
        nu_dot_0, nu_dot_1, uv_dd_0, uv_dd_1
            ``nu_dot = nu_dot_0 + nu_dot_1 r_dot`` (3,) and
            ``(u_dd, v_dd) = uv_dd_0 + uv_dd_1 r_dot`` (2,).
        """
        state = np.asarray(state, dtype=float)
        bias = np.asarray(self.dynamics.bias(state), dtype=float).tolist()
        u_dot, v_dot, r_dot_0, uv_dd_0, uv_dd_1 = self._affine(
            state, bias, forward_acceleration, forward_jerk)
        E_inv = self.E_inv
        return (np.array([u_dot, v_dot, r_dot_0]), E_inv[:, 1].copy(), np.array(uv_dd_0),
                np.array(uv_dd_1))

    def _affine(self, state: NDArray[np.float64], bias: list[float],
                forward_acceleration: float, forward_jerk: float
                ) -> tuple[float, float, float, tuple[float, float], tuple[float, float]]:
        """:meth:`accelerations` in floats, with the bias ``n(state)`` already evaluated.

        Returns ``u_dot, v_dot, r_dot`` at ``r_dot = 0`` (the first two do not depend on it),
        ``(u_dd, v_dd)`` at ``r_dot = 0`` and their slopes in ``r_dot``.
        """
        (e00, e01, e02), (e10, e11, e12), (e20, e21, e22) = self._E_inv
        wx, wy = self._wx, self._wy
        lateral_bias = -(wx * bias[0] + wy * bias[1])
        nu0 = e00 * forward_acceleration + e02 * lateral_bias
        nu1 = e10 * forward_acceleration + e12 * lateral_bias
        nu2 = e20 * forward_acceleration + e22 * lateral_bias
        dynamics = self.dynamics
        if self._jacobian_rows:
            (j00, j01, j02), (j10, j11, j12), _ = dynamics.bias_jacobian_rows(state)
        else:
            (j00, j01, j02), (j10, j11, j12), _ = dynamics.bias_jacobian(state).tolist()
        l0, l1, l2 = wx * j00 + wy * j10, wx * j01 + wy * j11, wx * j02 + wy * j12
        lateral_rate = l0 * nu0 + l1 * nu1 + l2 * nu2
        heading = getattr(dynamics, "bias_heading_derivative", None)
        if heading is not None:  # a bias that turns with the heading (a known current)
            turned = heading(state)
            lateral_rate += float(wx * turned[0] + wy * turned[1]) * float(state[5])
        slope = -(l0 * e01 + l1 * e11 + l2 * e21)
        uv_dd_0 = (e00 * forward_jerk - e02 * lateral_rate,
                   e10 * forward_jerk - e12 * lateral_rate)
        return nu0, nu1, nu2, uv_dd_0, (e02 * slope, e12 * slope)

    def factor(self, state: ArrayLike, forward_acceleration: float = 0.0) -> float:
        """The coefficient ``1 + d beta_dd / d r_dot`` of the C' equation at ``state``."""
        u, v = float(state[3]), float(state[4])
        nu2 = u * u + v * v
        if nu2 == 0.0:
            raise ValidationError("state", "a moving vehicle (nu > 0)", state)
        _, _, _, uv_dd_1 = self.accelerations(state, forward_acceleration, 0.0)
        return 1.0 + (u * uv_dd_1[1] - v * uv_dd_1[0]) / nu2


def preferential_direction_factor(dynamics: object, forward_axis: float,
                                  state: ArrayLike) -> float:
    """Return ``1 + d beta_dd / d r_dot`` for a forward-and-turn vehicle at ``state``.

    C' divides by it. For :class:`varact.plant.LapierreAUV` with ``forward_axis = 0`` it is
    ``1 - (m_ur / m_v) cos^2 beta``; for a frictionless symmetric rigid body
    ``sin^2(beta - alpha)``.
    """
    return ForwardTurnModel(dynamics, forward_axis).factor(np.asarray(state, dtype=float))


class LawCPrime(PerStepLaw):
    """Law C' (eq. 29) as a task stack, for colinear thrusters along ``forward_axis``.

    Parameters
    ----------
    target
        The path with its virtual-target law.
    dynamics
        The vehicle's dynamics model (``M``, ``bias``, ``bias_jacobian``).
    forward_axis
        Body angle ``alpha`` [rad] of the forward axis rho (the selector finds it).
    speed
        Reference for the speed along rho [m/s], > 0 (default 1).
    k_u
        Forward-speed gain [1/s] (default 2).
    k1, k0
        Course gains [1/s, 1/s^2], > 0 (``X^2 + k1 X + k0`` Hurwitz); default 2 and 1.
    approach
        Approach angle (default ``ApproachAngle()``).
    min_speed
        Below this speed [m/s] the sideslip and its derivatives are undefined; the course task
        then turns the forward axis towards the wanted course ``theta_c + delta`` with the same
        gains (default 0.05).
    factor_tolerance
        Smallest acceptable preferential-direction factor (default 0.05); closer to zero the
        law raises :class:`~varact.errors.LawUnavailableError` rather than dividing by it.
    weights
        Relative weights of the ``speed`` and ``course`` tasks (default 1, 1), multiplying
        the normalisation ``1 / scale^2`` (module docstring).
    row_scales
        ``(speed_scale [m/s^2], course_scale [rad/s^2])``; default ``(k_u u_ref(0),
        k0 pi)``.

    Raises
    ------
    LawUnavailableError
        At construction if the model has no preferential direction: the factor, probed moving
        along rho at the reference speed with sideslips up to 60 deg from it, is below
        ``factor_tolerance`` (frictionless symmetric rigid body, ``m_ur / m_v >= 1``), or if M
        couples sway and yaw (see :class:`ForwardTurnModel`).
    """

    name = "C'"

    def __init__(
        self,
        target: VirtualTarget,
        dynamics: object,
        forward_axis: float = 0.0,
        speed: float | SpeedReference = 1.0,
        k_u: float = 2.0,
        k1: float = 2.0,
        k0: float = 1.0,
        approach: ApproachAngle | None = None,
        min_speed: float = 0.05,
        factor_tolerance: float = 0.05,
        weights: tuple[float, float] = (1.0, 1.0),
        row_scales: tuple[float, float] | None = None,
    ):
        if not isinstance(target, VirtualTarget):
            raise ValidationError("target", "a VirtualTarget", target)
        self.target = target
        self.speed = as_speed_reference(speed)
        self.k_u = check_positive("k_u", k_u)
        self.k1 = check_positive("k1", k1)
        self.k0 = check_positive("k0", k0)
        self.approach = approach if approach is not None else ApproachAngle()
        if not isinstance(self.approach, ApproachAngle):
            raise ValidationError("approach", "an ApproachAngle", approach)
        self.min_speed = check_positive("min_speed", min_speed)
        self.factor_tolerance = check_positive("factor_tolerance", factor_tolerance)
        if len(weights) != 2:
            raise ValidationError("weights", "two positive weights (speed, course)", weights)
        self.weights = tuple(check_positive(f"weights[{i}]", w) for i, w in enumerate(weights))
        if row_scales is None:
            row_scales = (self.k_u * abs(float(self.speed(0.0)[0])), self.k0 * math.pi)
        if len(row_scales) != 2:
            raise ValidationError("row_scales", "two positive scales (speed [m/s^2], course "
                                  "[rad/s^2])", row_scales)
        self.row_scales = tuple(check_positive(f"row_scales[{i}]", value)
                                for i, value in enumerate(row_scales))
        self._row_weights = (self.weights[0] / self.row_scales[0] ** 2,
                             self.weights[1] / self.row_scales[1] ** 2)
        self.dynamics = dynamics
        self.model = ForwardTurnModel(dynamics, forward_axis)
        self._check_preferential_direction()
        alpha = self.model.alpha
        self._ca, self._sa = math.cos(alpha), math.sin(alpha)
        self._speed_row = np.array([[self._ca, self._sa, 0.0]])
        self._speed_row.setflags(write=False)
        self._lateral = LateralRow(self.model.w, self.model.lateral_inertia)
        self._bias_terms = has_bias_terms(dynamics)

    @property
    def forward_axis(self) -> float:
        """``alpha`` [rad]."""
        return self.model.alpha

    def with_forward_axis(self, forward_axis: float) -> LawCPrime:
        """A copy of this law for another forward axis (same gains)."""
        return LawCPrime(self.target, self.dynamics, forward_axis, self.speed, self.k_u,
                         self.k1, self.k0, self.approach, self.min_speed, self.factor_tolerance,
                         self.weights, self.row_scales)

    def lateral_task(self, state: ArrayLike, A: ArrayLike) -> Task | None:
        """The hard ``lateral`` row (no force across the forward axis), or None if moot.

        ``(w^T M / |w^T M|) nu_dot = -w^T n / |w^T M|`` at priority 0; None when no column of
        ``A`` (3 x n) pushes across rho by more than ``1e-9`` of the strongest push.
        """
        bias = np.asarray(self.dynamics.bias(np.asarray(state, dtype=float)), dtype=float)
        return no_lateral_force_task(self.model.w, self.model.lateral_inertia, bias, A,
                                     self._row_weights[0])

    def _check_preferential_direction(self) -> None:
        speed = self.speed(0.0)[0]
        alpha = self.model.alpha
        worst = math.inf
        worst_angle = 0.0
        for slip in np.radians(np.linspace(-60.0, 60.0, 13)):
            angle = alpha + slip
            state = np.array([0.0, 0.0, 0.0, speed * math.cos(angle), speed * math.sin(angle),
                              0.0])
            value = self.model.factor(state)
            if value < worst:
                worst, worst_angle = value, float(slip)
        if worst < self.factor_tolerance:
            ratio = ""
            dynamics = self.dynamics
            if hasattr(dynamics, "m_ur") and hasattr(dynamics, "m_v"):
                ratio = f" (here m_ur/m_v = {dynamics.m_ur / dynamics.m_v:.3g})"
            raise LawUnavailableError(
                "law C' cannot work with this model: it has no preferential direction of motion. "
                "C' steers the course through the yaw and must predict beta_ddot, which depends "
                "on r_dot through the dynamics; the equation r_dot (1 + d beta_dd/d r_dot) = ... "
                f"has a factor {worst:.3g} (< {self.factor_tolerance:g}) when moving "
                f"{math.degrees(worst_angle):.0f} deg from the forward axis at {speed:g} m/s, so "
                "turning does not change the course there (the vehicle slips sideways as easily "
                "as it goes forward). This happens for a frictionless symmetric rigid body "
                "(factor sin^2(beta - alpha)) and for the Lapierre AUV when m_ur/m_v >= 1"
                f"{ratio}. Use a model with sway harder than surge, or actuation for law C."
            )

    def tasks(self, t: float, state: ArrayLike, s: float,
              A: ArrayLike | None = None) -> TaskStack:
        """Evaluate the law.

        ``A`` (3 x n, optional): the actuation matrix; with it the hard ``lateral`` row is
        added when some thruster can push across the forward axis (module docstring).

        Returns
        -------
        TaskStack
            ``lateral`` (priority 0, when applicable), ``speed`` (row ``[cos a, sin a, 0]``)
            and ``course`` (row ``[0, 0, 1]``), both priority 1, weighted ``weight / scale^2``.
            ``info`` holds ``beta_dot``, ``beta_ddot`` (at the returned r_dot),
            ``factor``, ``psi_dot``, ``delta``, ``delta_dot``, ``delta_ddot``.

        Raises
        ------
        LawUnavailableError
            If the factor falls below ``factor_tolerance`` at this state.
        """
        t = as_finite_float("t", t)
        return LawCPrime._tasks(self, t, unpack_state(state), s, A)

    def _tasks(self, t: float, values: tuple[float, ...] | list[float], s: float,
               A: ArrayLike | None) -> TaskStack:
        """:meth:`tasks` from a checked time and state (six floats): the per-step path.

        The approach angle's rates (:meth:`ApproachAngle.rates`), the target acceleration and
        ``y1_ddot`` (:mod:`varact.guidance.frenet`) are written out for the default approach
        angle: the same operations in the same order, so the same floating-point results.
        """
        x, y, theta_m, u, v, r = values
        errors = self.target._errors(x, y, theta_m, u, v, s)
        (_, _, _, theta_c, kappa, dkappa, s1, y1, nu, beta, psi, s_dot, s1_dot, y1_dot,
         at_end) = errors
        alpha = self.model.alpha
        ca, sa = self._ca, self._sa
        speed = self.speed
        if type(speed) is SpeedReference and speed.function is None:  # a constant reference
            u_ref, u_ref_dot, u_ref_ddot = speed.value, 0.0, 0.0
        else:
            u_ref, u_ref_dot, u_ref_ddot = speed(t)
        u_rho = ca * u + sa * v
        k_u = self.k_u
        forward = u_ref_dot + k_u * (u_ref - u_rho)
        forward_jerk = u_ref_ddot - k_u * forward
        approach = self.approach
        delta, delta_dot, gain, tanh = first_rates(approach, y1, y1_dot)  # delta_ddot below
        w_speed, w_course = self._row_weights
        state_array = np.array(values, dtype=float)
        bias = None
        head: tuple[Task, ...] = ()
        lateral = None if A is None else self._lateral.row(A)
        if lateral is not None:
            bias = bias_values(self.dynamics, self._bias_terms, values, state_array)
            head = (self._lateral.task(lateral, bias, w_speed),)
        if not math.isfinite(forward):
            _check_finite("speed", forward)
        speed_target = _empty(1)
        speed_target[0] = forward
        speed_task = _new(Task)
        speed_task.__dict__.update(name="speed", S=self._speed_row, target=speed_target,
                                   priority=1, weight=w_speed)
        finished = at_end and self.target.end == "stop"
        k1, k0 = self.k1, self.k0
        if nu < self.min_speed:
            heading_d = theta_c + delta - alpha
            r_dot = -k1 * r + k0 * (_PI - (_PI - (heading_d - theta_m)) % _TWO_PI)
            _check_finite("course", r_dot)
            course = Task._unchecked("course", _YAW_ROW, np.array([r_dot]), 1, w_course)
            return TaskStack._unchecked((*head, speed_task, course), self.name, errors, finished,
                                        {"delta": delta, "delta_dot": delta_dot,
                                         "low_speed": True})
        if bias is None:
            bias = bias_values(self.dynamics, self._bias_terms, values, state_array)
        u_dot, v_dot, _, uv_dd_0, uv_dd_1 = self.model._affine(
            state_array, bias, forward, forward_jerk)  # u_dot, v_dot independent of r_dot
        nu2 = nu * nu
        nu_dot = (u * u_dot + v * v_dot) / nu
        beta_dot = (u * v_dot - v * u_dot) / nu2
        psi_dot = r + beta_dot - kappa * s_dot
        # beta_dd = N_dot / nu^2 - N D_dot / nu^4, N = u v_dot - v u_dot, D = nu^2
        numerator = u * v_dot - v * u_dot
        d_dot = 2.0 * (u * u_dot + v * v_dot)
        b0 = (u * uv_dd_0[1] - v * uv_dd_0[0]) / nu2 - numerator * d_dot / (nu2 * nu2)
        b1 = (u * uv_dd_1[1] - v * uv_dd_1[0]) / nu2
        cos_psi, sin_psi = math.cos(psi), math.sin(psi)
        if at_end:
            s_ddot = 0.0
        else:  # frenet.target_acceleration
            s_ddot = nu_dot * cos_psi - nu * sin_psi * psi_dot + self.target.k_s * s1_dot
        theta_c_ddot = dkappa * s_dot ** 2 + kappa * s_ddot
        # frenet.error_accelerations (its y1_ddot)
        kappa_dot = dkappa * s_dot
        y1_ddot = (nu_dot * sin_psi + nu * cos_psi * psi_dot
                   - (kappa_dot * s_dot + kappa * s_ddot) * s1 - kappa * s_dot * s1_dot)
        delta_ddot = second_rate(approach, y1, y1_dot, y1_ddot, gain, tanh)
        factor = 1.0 + b1
        if factor < self.factor_tolerance:
            raise LawUnavailableError(
                f"law C' lost its preferential direction at this state: the factor "
                f"1 + d beta_dd/d r_dot = {factor:.3g} < {self.factor_tolerance:g} "
                f"(beta = {math.degrees(beta):.1f} deg, nu = {nu:.3g} m/s), so the course "
                f"cannot be steered through the yaw")
        rhs = (theta_c_ddot - b0 + delta_ddot + k1 * (delta_dot - psi_dot)
               + k0 * (_PI - (_PI - (delta - psi)) % _TWO_PI))
        r_dot = float(rhs / factor)
        b0, b1, factor = float(b0), float(b1), float(factor)
        if not math.isfinite(r_dot):
            _check_finite("course", r_dot)
        course_target = _empty(1)
        course_target[0] = r_dot
        course = _new(Task)
        course.__dict__.update(name="course", S=_YAW_ROW, target=course_target, priority=1,
                               weight=w_course)
        info = {
            "delta": delta, "delta_dot": delta_dot, "delta_ddot": delta_ddot,
            "beta_dot": beta_dot, "beta_ddot": b0 + b1 * r_dot, "factor": factor,
            "psi_dot": psi_dot, "nu_dot": nu_dot, "u_rho_dot_d": forward, "r_dot_d": r_dot,
            "low_speed": False,
        }
        stack = _new(TaskStack)
        stack.__dict__.update(tasks=(*head, speed_task, course), law=self.name, errors=errors,
                              finished=finished, info=info)
        return stack

    def __repr__(self) -> str:
        return (f"LawCPrime({self.target!r}, forward_axis={self.forward_axis:g}, "
                f"speed={self.speed!r}, k_u={self.k_u:g}, k1={self.k1:g}, k0={self.k0:g})")
