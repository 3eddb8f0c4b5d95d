"""Law gains from loop specifications (natural frequency and damping, or bandwidth).

With the allocation delivering the tasks, laws C and C' make the path errors linear loops with
known poles about steady following (see :func:`closed_form_poles`):

========================  =================================  ================================
loop                      law C                              law C'
========================  =================================  ================================
speed                     ``-k_nu``                          ``-k_u`` (along the forward axis)
course ``chi``            ``-k_psi``                         ``X^2 + k1 X + k0``
cross-track ``y1``        ``-nu theta_a k_delta`` (line)     same
along-track ``s1``        ``-k_s`` (line)                    same
orientation               ``X^2 + k1 X + k0`` (rank 3)       (none: the heading steers)
========================  =================================  ================================

On a circle of curvature kappa the along- and cross-track errors couple:
``X^2 + (k_s + nu a) X + k_s nu a + kappa^2 nu^2`` with ``a = theta_a k_delta``. Law C' adds
the sway zero dynamics, a property of the vehicle, not of the gains.

:func:`gains_from_specs` inverts these: a first-order loop from its bandwidth ``omega``
(pole at ``-omega``), a second-order loop from ``(omega, zeta)``
(``X^2 + 2 zeta omega X + omega^2``). Law C's course and cross-track loops are a cascade of
two first-order loops, so a second-order specification of them needs ``zeta >= 1``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from varact._validation import as_finite_float, check_in_interval, check_positive
from varact.errors import ValidationError

__all__ = ["LawGains", "closed_form_poles", "gains_from_specs", "second_order_gains"]


def second_order_gains(natural_frequency: float, damping: float) -> tuple[float, float]:
    """``(k1, k0) = (2 zeta omega, omega^2)`` for ``X^2 + k1 X + k0`` [1/s, 1/s^2]."""
    omega = check_positive("natural_frequency", natural_frequency)
    zeta = check_positive("damping", damping)
    return 2.0 * zeta * omega, omega * omega


def _spec(name: str, value: Any) -> tuple[float, float | None]:
    """``omega`` (first order) or ``(omega, zeta)``."""
    if isinstance(value, (tuple, list)):
        if len(value) != 2:
            raise ValidationError(name, "a bandwidth omega [rad/s] or (omega, zeta)", value)
        return check_positive(f"{name} natural frequency", value[0]), \
            check_positive(f"{name} damping", value[1])
    return check_positive(f"{name} bandwidth", value), None


@dataclass(frozen=True)
class LawGains:
    """Gains of law C or C' with the shared approach angle and virtual target.

    Attributes
    ----------
    law
        ``"C"`` or ``"C'"``.
    k_speed
        ``k_nu`` (C) or ``k_u`` (C') [1/s].
    k_psi
        Course gain of law C [1/s] (None for C').
    k1, k0
        Orientation gains of law C, course gains of law C' [1/s, 1/s^2].
    k_delta, theta_a
        Approach angle ``delta = -theta_a tanh(k_delta y1)`` [1/m, rad].
    k_s
        Virtual-target gain [1/s].
    speed
        Speed reference nu_ref (or u_ref) [m/s] the cross-track gain was set for.
    """

    law: str
    k_speed: float
    k_psi: float | None
    k1: float
    k0: float
    k_delta: float
    theta_a: float
    k_s: float
    speed: float

    def follower(self, path: Any, dynamics: Any, orientation: Any = None, **options: Any):
        """A :class:`~varact.guidance.PathFollower` running these gains (law forced)."""
        from varact.guidance import ApproachAngle, PathFollower

        approach = ApproachAngle(self.theta_a, self.k_delta)
        if self.law == "C":
            return PathFollower(path, dynamics, speed=self.speed, orientation=orientation,
                                approach=approach, k_s=self.k_s, law="C",
                                law_c_options={"k_nu": self.k_speed, "k_psi": self.k_psi,
                                               "k1": self.k1, "k0": self.k0}, **options)
        return PathFollower(path, dynamics, speed=self.speed, approach=approach, k_s=self.k_s,
                            law="C'", law_c_prime_options={"k_u": self.k_speed, "k1": self.k1,
                                                           "k0": self.k0}, **options)

    def poles(self, curvature: float = 0.0, speed: float | None = None,
              orientation: bool = True) -> NDArray[np.complex128]:
        """The closed-form poles of the loop, see :func:`closed_form_poles`."""
        return closed_form_poles(self, curvature, speed, orientation)


def closed_form_poles(gains: LawGains, curvature: float = 0.0, speed: float | None = None,
                      orientation: bool = True) -> NDArray[np.complex128]:
    """Poles of the linearised path-error loop from the gains (module table), sorted.

    Parameters
    ----------
    gains
        The law's gains.
    curvature
        Path curvature kappa [1/m] (0 on a line).
    speed
        Steady speed nu [m/s] (default the gains' reference; law C' on a circle moves faster
        than ``u_ref`` by its steady sway).
    orientation
        Include law C's orientation pair (rank-3 actuation).

    Returns
    -------
    numpy.ndarray
        Speed, course, along/cross-track (and orientation) poles; law C' leaves out the sway
        zero dynamics.
    """
    kappa = as_finite_float("curvature", curvature)
    nu = gains.speed if speed is None else check_positive("speed", speed)
    a = gains.theta_a * gains.k_delta
    poles: list[complex] = [-gains.k_speed]
    poles += list(np.roots([1.0, gains.k_s + nu * a, gains.k_s * nu * a + (kappa * nu) ** 2]))
    if gains.law == "C":
        poles.append(-gains.k_psi)
        if orientation:
            poles += list(np.roots([1.0, gains.k1, gains.k0]))
    else:
        poles += list(np.roots([1.0, gains.k1, gains.k0]))
    return np.sort_complex(np.array(poles, dtype=complex))


def gains_from_specs(law: str, *, speed: float, course: float | tuple[float, float],
                     cross_track: float | None = None,
                     orientation: tuple[float, float] | None = None,
                     target: float = 1.0, nu_ref: float = 1.0,
                     theta_a: float = 0.5 * math.pi) -> LawGains:
    """Law gains that place the poles of the linearised loops on a line.

    Parameters
    ----------
    law
        ``"C"`` or ``"C'"``.
    speed
        Speed-loop bandwidth [rad/s] (pole at ``-speed``).
    course
        Law C: the course bandwidth [rad/s] (``k_psi``) with ``cross_track`` given, or
        ``(omega, zeta)`` with ``zeta >= 1`` for the cascade of course and cross-track loops
        (the faster pole goes to the course). Law C': ``(omega, zeta)`` of
        ``chi'' + k1 chi' + k0 chi = 0``.
    cross_track
        Cross-track bandwidth [rad/s] (``nu_ref theta_a k_delta``); required except for law
        C with a second-order ``course``.
    orientation
        ``(omega, zeta)`` of law C's orientation loop (default ``(1, 1)``: k1 = 2, k0 = 1).
    target
        Bandwidth of the along-track error [rad/s] (``k_s``, default 1).
    nu_ref, theta_a
        Speed reference [m/s] and largest approach angle [rad] the gains are for.

    Returns
    -------
    LawGains
    """
    if law not in ("C", "C'"):
        raise ValidationError("law", "'C' or \"C'\"", law)
    speed_gain = check_positive("speed", speed)
    k_s = check_positive("target", target)
    nu_ref = check_positive("nu_ref", nu_ref)
    theta_a = check_in_interval("theta_a", theta_a, 0.0, 0.5 * math.pi, low_open=True)
    omega, zeta = _spec("course", course)
    k_psi = None
    if law == "C":
        if zeta is None:
            k_psi = omega
            if cross_track is None:
                raise ValidationError("cross_track", "a bandwidth [rad/s] when course is a "
                                      "bandwidth", None)
            lateral = check_positive("cross_track", cross_track)
        else:
            if cross_track is not None:
                raise ValidationError("cross_track", "None when course is (omega, zeta) "
                                      "(the pair sets both loops)", cross_track)
            if zeta < 1.0:
                raise ValidationError(
                    "course", "damping >= 1 for law C (its course and cross-track loops are "
                    "two first-order loops in cascade: real poles only)", zeta,
                    "Give the course and cross-track bandwidths separately, or zeta >= 1.")
            root = math.sqrt(zeta * zeta - 1.0)
            k_psi, lateral = omega * (zeta + root), omega * (zeta - root)
        k1, k0 = second_order_gains(*(orientation if orientation is not None else (1.0, 1.0)))
    else:
        if zeta is None:
            raise ValidationError("course", "(omega, zeta) for law C' (a second-order loop)",
                                  course)
        if orientation is not None:
            raise ValidationError("orientation", "None for law C' (the heading steers the "
                                  "course)", orientation)
        k1, k0 = second_order_gains(omega, zeta)
        if cross_track is None:
            raise ValidationError("cross_track", "a bandwidth [rad/s]", None)
        lateral = check_positive("cross_track", cross_track)
    k_delta = lateral / (nu_ref * theta_a)
    return LawGains(law, speed_gain, k_psi, k1, k0, k_delta, theta_a, k_s, nu_ref)
