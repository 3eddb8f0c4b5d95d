"""The vectoring law: one force axis and a moment, steered by the heading (docs/laws-vectoring.md).

When the working thrusters push along one body axis ``e_a`` (body angle ``a``) on different
lines, they give an axial force ``T`` and an independent moment, rank 2. Law C' then steers the
course through the yaw, which needs a preferential direction of motion; without one (equal
surge and sway inertia and damping, e.g. a vectored ROV left with an antiparallel pair) it is
singular. This law instead *points the force axis where the path needs force* and thrusts
along it, like a hovercraft or a vessel with a single thrust axis.

Outer loop (inertial frame, ``p`` the position, ``R(theta)`` the body-to-inertial rotation):

- wanted course ``chi_d = theta_c + delta(y1)``, wanted velocity ``v_d = U n(chi_d)`` with
  ``n(x) = (cos x, sin x)``, ``chi_d_dot = kappa s_dot + delta_dot``;
- wanted acceleration ``a_d = v_d_dot + k_v (v_d - p_dot)``,
  ``v_d_dot = U_dot n(chi_d) + U chi_d_dot n'(chi_d)``;
- the body accelerations that realise it, ``nu_dot_d = R^T a_d + r (v, -u)``, and the force
  they need, ``tau_d = M nu_dot_d + n(nu)`` (planar part ``F_d``, inertial ``R F_d``).

Inner loop: the heading that aligns the axis with that force, ``theta_d = atan2(R F_d) - a``,
tracked with ``r_dot = theta_d_ddot + k1 (theta_d_dot - r) + k0 wrap(theta_d - theta)`` where
``theta_d_dot`` and ``theta_d_ddot`` are the rotation rate and acceleration of ``R F_d``
predicted with the acceleration equal to ``a_d`` (exact on a line or a circle at steady
state, and whenever the loops track; see :meth:`LawVectoring.wanted_force`).

Tasks (body accelerations, same allocators as C and C'): ``lateral`` (priority 0, the no-force-
across-the-axis row of C', only when some working thruster can push across it), ``thrust``
``[cos a, sin a, 0] nu_dot = e_a . nu_dot_d`` and ``heading`` ``[0, 0, 1] nu_dot = r_dot``
(priority 1), weighted like C' (``1 / scale^2``, ``thrust_scale = k_v U``,
``heading_scale = k0 pi``, the loops' demands at their largest errors).

For a vehicle with equal surge and sway inertia and linear damping (no preferential
direction) the translation ``m p_ddot = -d p_dot + T n(theta + a)`` does not depend on the
heading except through the thrust direction: with the axis aligned, ``p_ddot = a_d`` exactly,
the velocity error ``e_v = p_dot - v_d`` obeys ``e_v_dot = -k_v e_v`` and
``V = (s1^2 + y1^2) / 2`` decreases as for the kinematic law,
``V_dot = -k_s s1^2 + U y1 sin(delta) <= 0`` once ``e_v = 0``. The docs page gives the cascade
argument with heading errors and the region where it holds (``|F_d| >= min_force``).

Below ``min_force`` [N] the wanted force has no usable direction (a frictionless vehicle
cruising straight): the law then keeps the heading it has (``theta_d = theta``, ``r`` damped)
and still thrusts along the axis.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from varact._validation import as_finite_float, check_nonnegative, check_positive
from varact.errors import ValidationError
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
from varact.guidance.tasks import LateralRow, Task, TaskStack
from varact.guidance.virtual_target import PathErrors, VirtualTarget

__all__ = ["LawVectoring"]

_YAW_ROW = np.array([[0.0, 0.0, 1.0]])
_YAW_ROW.setflags(write=False)
_PI = math.pi
_TWO_PI = 2.0 * math.pi
#: the per-step path sets the fields of its frozen Task / TaskStack records directly (what
#: Task._unchecked does)
_new = object.__new__
_empty = np.empty
#: the keys of :meth:`LawVectoring.wanted_force`, in the order of ``_wanted_terms``
_WANTED = ("chi_d", "chi_d_dot", "chi_d_ddot", "a_x", "a_y", "F_x", "F_y", "F_dot_x",
           "F_dot_y", "F_ddot_x", "F_ddot_y", "nu_dot_u", "nu_dot_v", "delta", "delta_dot",
           "e_v")


class LawVectoring(PerStepLaw):
    """Thrust vectoring by yaw for rank-2 actuation with one force axis (module docstring).

    Parameters
    ----------
    target
        The path with its virtual-target law.
    dynamics
        Dynamics model with ``M`` (3 x 3) and ``bias(state)``.
    forward_axis
        Body angle ``a`` [rad] of the force axis (the direction the thrusters push harder).
    speed
        Speed reference [m/s], > 0 (default 1).
    k_v
        Velocity gain [1/s] (default 1).
    k1, k0
        Heading gains [1/s, 1/s^2] (default 4 and 4: a critically damped heading loop at
        2 rad/s, faster than the velocity loop).
    approach
        Approach angle (default ``ApproachAngle()``).
    min_force
        [N] below which the wanted force has no usable direction (default 1e-6 times
        ``max(M) * U * k_v``, set at construction).
    weights
        Relative weights of ``thrust`` and ``heading`` (default 1, 1).
    """

    name = "vectoring"

    def __init__(
        self,
        target: VirtualTarget,
        dynamics: object,
        forward_axis: float = 0.0,
        speed: float | SpeedReference = 1.0,
        k_v: float = 1.0,
        k1: float = 4.0,
        k0: float = 4.0,
        approach: ApproachAngle | None = None,
        min_force: float | None = None,
        weights: tuple[float, float] = (1.0, 1.0),
    ):
        if not isinstance(target, VirtualTarget):
            raise ValidationError("target", "a VirtualTarget", target)
        for attribute in ("M", "bias"):
            if not hasattr(dynamics, attribute):
                raise ValidationError("dynamics", "a dynamics model with M and bias(state)",
                                      dynamics)
        self.target = target
        self.dynamics = dynamics
        self.M = np.asarray(dynamics.M, dtype=float)
        self.alpha = as_finite_float("forward_axis", forward_axis)
        self.speed = as_speed_reference(speed)
        self.k_v = check_positive("k_v", k_v)
        self.k1 = check_positive("k1", k1)
        self.k0 = check_positive("k0", k0)
        self.approach = approach if approach is not None else ApproachAngle()
        if not isinstance(self.approach, ApproachAngle):
            raise ValidationError("approach", "an ApproachAngle", approach)
        reference = abs(float(self.speed(0.0)[0]))
        if min_force is None:
            min_force = 1e-6 * float(np.abs(self.M).max()) * max(reference, 1e-3) * self.k_v
        self.min_force = check_nonnegative("min_force", min_force)
        if len(weights) != 2:
            raise ValidationError("weights", "two positive weights (thrust, heading)", weights)
        self.weights = tuple(check_positive(f"weights[{i}]", w) for i, w in enumerate(weights))
        self.row_scales = (self.k_v * max(reference, 1e-3), self.k0 * math.pi)
        self._row_weights = (self.weights[0] / self.row_scales[0] ** 2,
                             self.weights[1] / self.row_scales[1] ** 2)
        c, s = math.cos(self.alpha), math.sin(self.alpha)
        self._axis_row = np.array([[c, s, 0.0]])
        self.w = np.array([-s, c, 0.0])
        self._lateral = LateralRow(self.w, self.w @ self.M)
        self._ca, self._sa = c, s
        self._M_rows = self.M.tolist()
        self._bias_terms = has_bias_terms(dynamics)
        self._jacobian_rows = has_bias_jacobian_rows(dynamics)

    @property
    def forward_axis(self) -> float:
        """``a`` [rad]."""
        return self.alpha

    def with_forward_axis(self, forward_axis: float) -> LawVectoring:
        """A copy of this law for another force axis (same gains)."""
        law = LawVectoring(self.target, self.dynamics, forward_axis, self.speed, self.k_v,
                           self.k1, self.k0, self.approach, self.min_force, self.weights)
        return law

    def wanted_force(self, t: float, state: ArrayLike, s: float) -> dict[str, float]:
        """The outer loop at ``state``: wanted course, velocity, acceleration and force.

        Returns a dict with ``chi_d``, ``chi_d_dot``, ``chi_d_ddot`` [rad, rad/s, rad/s^2],
        ``a_x``, ``a_y`` (wanted inertial acceleration [m/s^2]), ``F_x``, ``F_y`` (wanted
        inertial planar force [N]), ``F_dot_x``, ``F_dot_y`` [N/s] and ``F_ddot_x``,
        ``F_ddot_y`` [N/s^2] (its rates, predicted with the acceleration the thrust along the
        current axis gives, the mean planar inertia and drag slope, and the third derivative
        of ``chi_d`` neglected), ``nu_dot_u``, ``nu_dot_v`` (the wanted body accelerations),
        ``delta``, ``delta_dot`` and ``e_v`` (velocity error norm [m/s]).
        """
        values = unpack_state(state)
        x, y, theta, u, v, _ = values
        full = np.array(values, dtype=float)
        errors = self.target._errors(x, y, theta, u, v, s)
        return self._wanted(t, values, full, errors,
                            bias_values(self.dynamics, self._bias_terms, values, full))

    def _wanted(self, t: float, values: tuple[float, ...] | list[float],
                full: NDArray[np.float64], errors: PathErrors,
                bias: list[float]) -> dict[str, float]:
        """:meth:`wanted_force` from checked values.

        ``values`` and ``full``: the state as floats and as an array; ``errors`` its path
        errors, ``bias`` the model's ``n(state)``.
        """
        return dict(zip(_WANTED, self._wanted_terms(t, values, full, errors, bias),
                        strict=True))

    def _wanted_terms(self, t: float, values: tuple[float, ...] | list[float],
                      full: NDArray[np.float64], errors: PathErrors,
                      bias: list[float]) -> tuple[float, ...]:
        """:meth:`_wanted` as a tuple in the order of ``_WANTED`` (the per-step path).

        The approach angle's rates (:meth:`ApproachAngle.rates`), the target acceleration and
        ``y1_ddot`` (:mod:`varact.guidance.frenet`) are written out for the default approach
        angle: the same operations in the same order, so the same floating-point results.
        """
        x, y, theta, u, v, r = values
        (_, _, _, theta_c, kappa, dkappa, s1, y1, nu, _, psi, s_dot, s1_dot, y1_dot,
         at_end) = errors
        speed_reference = self.speed
        if type(speed_reference) is SpeedReference and speed_reference.function is None:
            speed, speed_dot = speed_reference.value, 0.0
        else:
            speed, speed_dot, _ = speed_reference(t)
        ct, st = math.cos(theta), math.sin(theta)
        px_dot, py_dot = ct * u - st * v, st * u + ct * v
        approach = self.approach
        delta, delta_dot, gain, tanh = first_rates(approach, y1, y1_dot)  # delta_ddot below
        chi = theta_c + delta
        chi_dot = kappa * s_dot + delta_dot
        cc, sc = math.cos(chi), math.sin(chi)
        vdx, vdy = speed * cc, speed * sc
        vd_dot_x = speed_dot * cc - speed * chi_dot * sc
        vd_dot_y = speed_dot * sc + speed * chi_dot * cc
        k_v = self.k_v
        ax = vd_dot_x + k_v * (vdx - px_dot)
        ay = vd_dot_y + k_v * (vdy - py_dot)
        # body accelerations realising a_d (r_dot does not change u_dot, v_dot), the force
        udot = ct * ax + st * ay + r * v
        vdot = -st * ax + ct * ay - r * u
        (m00, m01, _), (m10, m11, _), _ = self._M_rows
        fu = m00 * udot + m01 * vdot + bias[0]
        fv = m10 * udot + m11 * vdot + bias[1]
        Fx, Fy = ct * fu - st * fv, st * fu + ct * fv
        mass = 0.5 * (m00 + m11)
        damping = self._damping(full)
        # the acceleration the thrusters will actually give: only the part of F_d along the
        # current axis (predicting with a_d itself would bias the rates by the heading error)
        ex, ey = math.cos(theta + self.alpha), math.sin(theta + self.alpha)
        along = ex * Fx + ey * Fy
        px_ddot = ax + (along * ex - Fx) / mass
        py_ddot = ay + (along * ey - Fy) / mass
        # rates of the errors with that acceleration, then chi_d_ddot
        if nu > 1e-9 and not at_end:
            nu_dot = (px_dot * px_ddot + py_dot * py_ddot) / nu
            course_rate = (px_dot * py_ddot - py_dot * px_ddot) / (nu * nu)
            psi_dot = course_rate - kappa * s_dot
            cos_psi, sin_psi = math.cos(psi), math.sin(psi)
            # frenet.target_acceleration, then frenet.error_accelerations (its y1_ddot)
            s_ddot = nu_dot * cos_psi - nu * sin_psi * psi_dot + self.target.k_s * s1_dot
            kappa_dot = dkappa * s_dot
            y1_ddot = (nu_dot * sin_psi + nu * cos_psi * psi_dot
                       - (kappa_dot * s_dot + kappa * s_ddot) * s1 - kappa * s_dot * s1_dot)
        else:
            s_ddot, y1_ddot = 0.0, 0.0
        delta_ddot = second_rate(approach, y1, y1_dot, y1_ddot, gain, tanh)
        chi_ddot = dkappa * s_dot ** 2 + kappa * s_ddot + delta_ddot
        # derivatives of v_d (second derivative of U and third of chi_d neglected)
        vdd_x = -speed * (chi_ddot * sc + chi_dot * chi_dot * cc) - 2 * speed_dot * chi_dot * sc
        vdd_y = speed * (chi_ddot * cc - chi_dot * chi_dot * sc) + 2 * speed_dot * chi_dot * cc
        vddd_x = speed * (-3.0 * chi_dot * chi_ddot * cc + chi_dot ** 3 * sc)
        vddd_y = speed * (-3.0 * chi_dot * chi_ddot * sc - chi_dot ** 3 * cc)
        jerk_x = vdd_x + k_v * (vd_dot_x - px_ddot)
        jerk_y = vdd_y + k_v * (vd_dot_y - py_ddot)
        snap_x = vddd_x + k_v * (vdd_x - jerk_x)
        snap_y = vddd_y + k_v * (vdd_y - jerk_y)
        return (chi, chi_dot, chi_ddot, ax, ay, Fx, Fy,
                mass * jerk_x + damping * px_ddot, mass * jerk_y + damping * py_ddot,
                mass * snap_x + damping * jerk_x, mass * snap_y + damping * jerk_y,
                udot, vdot, delta, delta_dot, math.hypot(px_dot - vdx, py_dot - vdy))

    def _damping(self, state: NDArray[np.float64]) -> float:
        """Mean planar drag slope [N s/m] at ``state`` (from the bias Jacobian when known)."""
        if self._jacobian_rows:
            rows = self.dynamics.bias_jacobian_rows(state)
            return 0.5 * (rows[0][0] + rows[1][1])
        jacobian = getattr(self.dynamics, "bias_jacobian", None)
        if jacobian is None:
            return 0.0
        J = jacobian(state)
        return 0.5 * float(J[0, 0] + J[1, 1])

    def tasks(self, t: float, state: ArrayLike, s: float,
              A: ArrayLike | None = None) -> TaskStack:
        """Evaluate the law.

        ``A`` (3 x n, optional) adds the hard ``lateral`` row when some working thruster can
        push across the axis.

        Returns
        -------
        TaskStack
            ``lateral`` (priority 0, when applicable), ``thrust`` and ``heading``
            (priority 1). ``info``: ``theta_d``, ``heading_error``, ``F_d`` (norm [N]),
            ``delta``, ``delta_dot``, ``e_v`` [m/s], ``aligned`` (False below ``min_force``).
        """
        t = as_finite_float("t", t)
        return LawVectoring._tasks(self, t, unpack_state(state), s, A)

    def _tasks(self, t: float, values: tuple[float, ...] | list[float], s: float,
               A: ArrayLike | None) -> TaskStack:
        """:meth:`tasks` from a checked time and state (six floats): the per-step path."""
        x, y, theta, u, v, r = values
        errors = self.target._errors(x, y, theta, u, v, s)
        full = np.array(values, dtype=float)
        bias = bias_values(self.dynamics, self._bias_terms, values, full)
        (_, _, _, _, _, Fx, Fy, Fdx, Fdy, Fddx, Fddy, nu_dot_u, nu_dot_v, delta, delta_dot,
         e_v) = self._wanted_terms(t, values, full, errors, bias)
        force2 = Fx * Fx + Fy * Fy
        force = math.sqrt(force2)
        if force > self.min_force:
            theta_d = math.atan2(Fy, Fx) - self.alpha
            cross = Fx * Fdy - Fy * Fdx
            theta_d_dot = cross / force2
            theta_d_ddot = ((Fx * Fddy - Fy * Fddx) / force2
                            - 2.0 * (Fx * Fdx + Fy * Fdy) * cross / (force2 * force2))
            heading_error = _PI - (_PI - (theta_d - theta)) % _TWO_PI  # wrap_angle
            aligned = True
        else:  # no usable direction: keep the heading, damp the turn rate
            theta_d, theta_d_dot, theta_d_ddot, heading_error, aligned = \
                theta, 0.0, 0.0, 0.0, False
        r_dot = theta_d_ddot + self.k1 * (theta_d_dot - r) + self.k0 * heading_error
        c, s_a = self._ca, self._sa
        axial = c * nu_dot_u + s_a * nu_dot_v
        w_thrust, w_heading = self._row_weights
        row = None if A is None else self._lateral.row(A)
        lateral = None if row is None else self._lateral.task(row, bias, w_thrust)
        if not (math.isfinite(axial) and math.isfinite(r_dot)):
            _check_finite("thrust", axial)
            _check_finite("heading", r_dot)
        thrust_target = _empty(1)
        thrust_target[0] = axial
        thrust = _new(Task)
        thrust.__dict__.update(name="thrust", S=self._axis_row, target=thrust_target,
                               priority=1, weight=w_thrust)
        heading_target = _empty(1)
        heading_target[0] = r_dot
        heading = _new(Task)
        heading.__dict__.update(name="heading", S=_YAW_ROW, target=heading_target, priority=1,
                                weight=w_heading)
        if lateral is not None:
            tasks: tuple[Task, ...] = (lateral, thrust, heading)
        else:
            tasks = (thrust, heading)
        info = {"theta_d": theta_d, "theta_d_dot": theta_d_dot, "heading_error": heading_error,
                "F_d": force, "theta_d_ddot": theta_d_ddot, "delta": delta,
                "delta_dot": delta_dot, "e_v": e_v, "aligned": aligned, "r_dot_d": r_dot,
                "axial_d": axial}
        stack = _new(TaskStack)
        stack.__dict__.update(tasks=tasks, law=self.name, errors=errors,
                              finished=errors.at_end and self.target.end == "stop", info=info)
        return stack

    def __repr__(self) -> str:
        return (f"LawVectoring({self.target!r}, forward_axis={self.alpha:g}, "
                f"speed={self.speed!r}, k_v={self.k_v:g}, k1={self.k1:g}, k0={self.k0:g})")
