"""The virtual target: where on the path the vehicle is compared, and how it moves.

The target's arc length ``s`` follows ``s_dot = nu cos(psi) + k_s s1`` (Lapierre et al.
2006, extended to a velocity with sideslip): it runs ahead when the vehicle is ahead of it
(``s1 > 0``) and waits when it is behind, which removes the singularity of the closest-point
projection. :class:`VirtualTarget` bundles the path, the gain ``k_s`` and the explicit
behaviour at the end of an open path; :class:`PathErrors` is everything the laws need about
the current errors.
"""

from __future__ import annotations

import math
from typing import NamedTuple

from numpy.typing import ArrayLike

from varact._validation import as_finite_float, check_positive
from varact.errors import PathEndReached, ValidationError
from varact.guidance._state import unpack_state
from varact.guidance.paths.base import Path

__all__ = ["END_BEHAVIOURS", "PathErrors", "VirtualTarget"]

_PI = math.pi
_TWO_PI = 2.0 * math.pi

#: builds a named tuple from a tuple of its fields (what its generated ``__new__`` does, without
#: the keyword handling): the per-step path's :class:`PathErrors`
_new_tuple = tuple.__new__

#: what happens when the target reaches the end of an open path
END_BEHAVIOURS = ("stop", "hold", "error")


class PathErrors(NamedTuple):
    """Path-following errors at one instant (SI units, angles in rad).

    An immutable record (a named tuple: built at every control step, so it is cheap to make).

    Attributes
    ----------
    s
        Target arc length [m].
    x_path, y_path
        Target point [m].
    theta_c, kappa, dkappa
        Path heading (unwrapped), curvature [1/m] and its rate ``dkappa/ds`` [1/m^2].
    s1, y1
        Along-track and cross-track errors [m].
    nu, beta
        Speed [m/s] and sideslip ``atan2(v, u)`` [rad] (0 when the vehicle is at rest).
    psi
        Course error ``theta_m + beta - theta_c`` wrapped to (-pi, pi].
    s_dot
        Target speed [m/s], after the end-of-path handling.
    s1_dot, y1_dot
        Error rates [m/s] (eq. 8) with that ``s_dot``.
    at_end
        The target is held at an end of an open path (``s_dot`` was clamped to 0 there).
    """

    s: float
    x_path: float
    y_path: float
    theta_c: float
    kappa: float
    dkappa: float
    s1: float
    y1: float
    nu: float
    beta: float
    psi: float
    s_dot: float
    s1_dot: float
    y1_dot: float
    at_end: bool


class VirtualTarget:
    """A path with its virtual-target law and end-of-path behaviour.

    Parameters
    ----------
    path
        The path to follow.
    k_s
        Gain of ``s_dot = nu cos(psi) + k_s s1`` [1/s], > 0 (default 1, the seed's value).
    end
        For an open path, what happens when the target reaches the end: ``"stop"`` (the
        target is held and the guidance output says the mission is finished, so the closed
        loop should stop), ``"hold"`` (the target is held at the end and guidance continues:
        the vehicle, whose speed stays positive, circles around the end point), or ``"error"``
        (:meth:`advance` raises :class:`~varact.errors.PathEndReached`). At the start of an
        open path the target is likewise held (``s_dot >= 0`` there) while the vehicle is
        behind it. Closed paths wrap and never end.

    Notes
    -----
    This object holds no mutable state: the arc length ``s`` is passed in, so the simulation
    can integrate it with the vehicle state (or call :meth:`advance` once per control step).
    """

    def __init__(self, path: Path, k_s: float = 1.0, end: str = "stop"):
        if not isinstance(path, Path):
            raise ValidationError("path", "a varact.guidance.paths.Path", path)
        if end not in END_BEHAVIOURS:
            raise ValidationError("end", "one of " + ", ".join(map(repr, END_BEHAVIOURS)), end)
        self.path = path
        self.k_s = check_positive("k_s", k_s)
        self.end = end

    def start(self, state: ArrayLike) -> float:
        """Initial arc length: the point of the path closest to the vehicle [m]."""
        x, y = unpack_state(state)[:2]
        return self.path.project(x, y)

    def errors(self, state: ArrayLike, s: float) -> PathErrors:
        """Return the errors of ``state`` ``[x, y, theta_m, u, v, r]`` for the target at ``s``."""
        x, y, theta_m, u, v, _ = unpack_state(state)
        return self._errors(x, y, theta_m, u, v, float(s))

    def _errors(self, x: float, y: float, theta_m: float, u: float, v: float,
                s: float) -> PathErrors:
        """:meth:`errors` from an already checked state and a float ``s``: the per-step path.

        The arithmetic of :mod:`varact.guidance.frenet`, written out (same operations, same
        order, so the same floating-point results).
        """
        if not math.isfinite(s):
            raise ValidationError("s", "a finite arc length [m]", s)
        path = self.path
        closed = path.closed
        point_s, x_path, y_path, theta_c, kappa, dkappa = (
            path._closed_values(s) if closed else path.evaluate(s))
        # frenet_errors
        dx = x - x_path
        dy = y - y_path
        c = math.cos(theta_c)
        sn = math.sin(theta_c)
        s1 = c * dx + sn * dy
        y1 = -sn * dx + c * dy
        nu = math.hypot(u, v)
        beta = math.atan2(v, u) if nu > 0.0 else 0.0
        # course_error (wrap_angle of theta_m + beta - theta_c)
        psi = _PI - (_PI - (theta_m + beta - theta_c)) % _TWO_PI
        cos_psi = math.cos(psi)
        s_dot = nu * cos_psi + self.k_s * s1  # target_rate
        at_end = False
        if not closed:
            length = path.length
            if (point_s >= length and s_dot > 0.0) or (point_s <= 0.0 and s_dot < 0.0):
                s_dot = 0.0
                at_end = point_s >= length
        # error_rates (eq. 8)
        s1_dot = nu * cos_psi - s_dot * (1.0 - kappa * y1)
        y1_dot = nu * math.sin(psi) - kappa * s_dot * s1
        return _new_tuple(PathErrors, (point_s, x_path, y_path, theta_c, kappa, dkappa, s1, y1,
                                       nu, beta, psi, s_dot, s1_dot, y1_dot, at_end))

    def rate(self, state: ArrayLike, s: float) -> float:
        """Return the target speed ``s_dot`` [m/s] (clamped at the ends of an open path)."""
        return self.errors(state, s).s_dot

    def advance(self, state: ArrayLike, s: float, dt: float,
                s_dot: float | None = None) -> tuple[float, bool]:
        """Move the target one step ``dt`` [s] (explicit Euler with the current state).

        ``s_dot`` is the target speed at ``(state, s)`` when the caller already has it (the
        :class:`PathErrors` of the same step); otherwise it is computed.

        Returns
        -------
        s, reached_end
            The new arc length (clamped to ``[0, L]`` on an open path, unwrapped on a closed
            one) and whether the target is at the end of an open path.

        Raises
        ------
        PathEndReached
            When ``end="error"`` and the target reaches the end.
        """
        step = check_positive("dt", dt)
        s = as_finite_float("s", s)
        rate = self.rate(state, s) if s_dot is None else as_finite_float("s_dot", s_dot)
        return self._advance(s, step, rate)

    def _advance(self, s: float, dt: float, s_dot: float) -> tuple[float, bool]:
        """:meth:`advance` with checked ``s``, ``dt`` and ``s_dot`` (the per-step path)."""
        new = s + s_dot * dt
        if self.path.closed:
            return new, False
        length = self.path.length
        if new >= length:
            if self.end == "error":
                raise PathEndReached(
                    f"the virtual target reached the end of the open path (s = {length:.6g} m)")
            return length, True
        return max(new, 0.0), False

    def __repr__(self) -> str:
        return f"VirtualTarget({self.path!r}, k_s={self.k_s:g}, end={self.end!r})"
