"""Law C (report eq. 15): speed and course through the sideslip, optional orientation.

For a vehicle with at least two working, non-colinear thrusters (condition 13) the velocity
direction can be steered directly, so ``psi`` obeys the first-order law (eq. 14)
``psi_dot = delta_dot + k_psi (delta - psi)``. With ``psi = theta_m + beta - theta_c``:

- speed: ``nu_dot_d = nu_ref_dot + k_nu (nu_ref - nu)``
- course: ``beta_dot_d = delta_dot + k_psi (delta - psi) - r + kappa s_dot``
- orientation (optional, rank-3 actuation):
  ``r_dot_d = th_dd + k1 (th_d - r) + k0 (th - theta_m)``

The tasks are rows of ``T(beta) = blockdiag(R(beta)^T, 1)`` acting on the body accelerations:
``[cos b, sin b, 0] nu_dot_body = nu_dot`` and ``[-sin b, cos b, 0] nu_dot_body = nu beta_dot``.

Behaviour as nu -> 0: the course row's target ``nu beta_dot_d`` goes to zero with the speed, so
the allocation problem stays bounded (no 1/nu). Below ``min_speed`` the sideslip is undefined;
the law then takes ``beta`` as the wanted course direction in the body frame,
``theta_c + delta - theta_m`` (so ``psi = delta``) and the speed task accelerates the vehicle
straight along it. Since ``nu_ref > 0``, ``nu_dot_d > 0`` whenever ``nu < nu_ref``: with exact
tracking ``nu(t) = nu_ref - (nu_ref - nu0) exp(-k_nu t) > 0`` for t > 0. The speed is strictly
positive by construction.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from varact._validation import as_finite_float, check_nonnegative, check_positive
from varact.errors import GuidanceError, ValidationError
from varact.guidance._state import PerStepLaw, unpack_state
from varact.guidance.approach import ApproachAngle, first_rates
from varact.guidance.frenet import target_acceleration
from varact.guidance.orientation import (
    AlongPath,
    FixedHeading,
    OrientationContext,
    OrientationTarget,
)
from varact.guidance.speed import SpeedReference, as_speed_reference
from varact.guidance.tasks import Task, TaskStack
from varact.guidance.virtual_target import VirtualTarget

__all__ = ["LawC"]

_YAW_ROW = np.array([[0.0, 0.0, 1.0]])
_YAW_ROW.setflags(write=False)
_PI = math.pi
_TWO_PI = 2.0 * math.pi
#: the laws' per-step path sets the fields of their frozen Task / TaskStack records directly
#: (what :meth:`Task._unchecked` does), the targets checked finite on the scalars
_new = object.__new__
_empty = np.empty


def _check_finite(name: str, value: float) -> None:
    """Refuse a non-finite task target (what :meth:`Task._trusted` checks, on a scalar)."""
    if not math.isfinite(value):
        raise GuidanceError(f"task {name!r}: non-finite target {np.array([value])}")


class LawC(PerStepLaw):
    """Law C of the source report (eq. 15) as a task stack.

    Parameters
    ----------
    target
        The path with its virtual-target law.
    speed
        Speed reference [m/s] (number or :class:`SpeedReference`), default 1.
    k_nu
        Speed gain [1/s] (default 2).
    k_psi
        Course gain [1/s] (default 2).
    approach
        Approach angle (default ``ApproachAngle()``: theta_a = pi/2, k_delta = 1).
    orientation
        Optional orientation target (:class:`FixedHeading`, :class:`FacePoint`,
        :class:`AlongPath`); without one there is no orientation task.
    k1, k0
        Orientation gains [1/s, 1/s^2] (default 2 and 1), both > 0.
    min_speed
        Below this speed [m/s] the sideslip is replaced by the wanted course (default 1e-3).
    weights
        Weights of the ``speed``, ``course`` and ``orientation`` tasks (default all 1).
    """

    name = "C"

    def __init__(
        self,
        target: VirtualTarget,
        speed: float | SpeedReference = 1.0,
        k_nu: float = 2.0,
        k_psi: float = 2.0,
        approach: ApproachAngle | None = None,
        orientation: OrientationTarget | None = None,
        k1: float = 2.0,
        k0: float = 1.0,
        min_speed: float = 1e-3,
        weights: tuple[float, float, float] = (1.0, 1.0, 1.0),
    ):
        if not isinstance(target, VirtualTarget):
            raise ValidationError("target", "a VirtualTarget", target)
        if orientation is not None and not isinstance(orientation, OrientationTarget):
            raise ValidationError("orientation", "an OrientationTarget or None", orientation)
        self.target = target
        self.speed = as_speed_reference(speed)
        self.k_nu = check_positive("k_nu", k_nu)
        self.k_psi = check_positive("k_psi", k_psi)
        self.approach = approach if approach is not None else ApproachAngle()
        if not isinstance(self.approach, ApproachAngle):
            raise ValidationError("approach", "an ApproachAngle", approach)
        self.orientation = orientation
        self.k1 = check_positive("k1", k1)
        self.k0 = check_positive("k0", k0)
        self.min_speed = check_nonnegative("min_speed", min_speed)
        if len(weights) != 3:
            raise ValidationError("weights", "three positive weights (speed, course, orientation)",
                                  weights)
        self.weights = tuple(check_positive(f"weights[{i}]", w) for i, w in enumerate(weights))
        #: the stacks :meth:`_tasks` refills in place (``reuse=True``), by number of tasks
        #: (stack, a memoryview of its S rows flat, the speed, course and orientation (or None)
        #: task fields)
        self._reused: dict[int, tuple[Any, ...]] = {}

    def tasks(self, t: float, state: ArrayLike, s: float, orientation: bool = True) -> TaskStack:
        """Evaluate the law.

        Parameters
        ----------
        t
            Time [s].
        state
            Vehicle state ``[x, y, theta_m, u, v, r]``.
        s
            Virtual-target arc length [m].
        orientation
            Include the orientation task (when the law has a target). The selector turns it
            off when the actuation has rank 2: the path then uses all of it.

        Returns
        -------
        TaskStack
            ``speed`` and ``course`` at priority 1, ``orientation`` at priority 2.
        """
        t = as_finite_float("t", t)
        x, y, theta_m, u, v, r = unpack_state(state)
        return LawC._tasks(self, t, x, y, theta_m, u, v, r, s, orientation)

    def _tasks_through_tasks(self, t: float, x: float, y: float, theta_m: float, u: float,
                             v: float, r: float, s: float, orientation: bool = True,
                             reuse: bool = False) -> TaskStack:
        """``_tasks`` of a subclass that overrides ``tasks``: its own ``tasks``."""
        return self.tasks(t, np.array([x, y, theta_m, u, v, r]), s, orientation)

    def _tasks(self, t: float, x: float, y: float, theta_m: float, u: float, v: float,
               r: float, s: float, orientation: bool = True, reuse: bool = False) -> TaskStack:
        """:meth:`tasks` from a checked time and state (floats): the per-step path.

        ``reuse``: refill this law's own stack, task objects and S rows in place (for a caller
        that keeps nothing of the stack beyond the step, :meth:`PathFollower._step_tasks`);
        the targets are a new array and ``info`` a new dict either way.
        """
        errors = self.target._errors(x, y, theta_m, u, v, s)
        (_, _, _, theta_c, kappa, dkappa, _, y1, nu, beta, psi, s_dot, s1_dot, y1_dot,
         at_end) = errors
        approach = self.approach
        delta, delta_dot, _, _ = first_rates(approach, y1, y1_dot)
        if nu < self.min_speed or nu == 0.0:
            beta = _PI - (_PI - (theta_c + delta - theta_m)) % _TWO_PI  # wrap_angle
            psi = delta
        speed = self.speed
        if type(speed) is SpeedReference and speed.function is None:  # a constant reference
            nu_ref, nu_ref_dot = speed.value, 0.0
        else:
            nu_ref, nu_ref_dot, _ = speed(t)
        nu_dot_d = nu_ref_dot + self.k_nu * (nu_ref - nu)
        psi_dot_d = delta_dot + self.k_psi * (_PI - (_PI - (delta - psi)) % _TWO_PI)
        theta_c_dot = kappa * s_dot
        beta_dot_d = psi_dot_d - r + theta_c_dot
        course_target = nu * beta_dot_d
        if not (math.isfinite(nu_dot_d) and math.isfinite(course_target)):
            _check_finite("speed", nu_dot_d)
            _check_finite("course", course_target)
        target = self.orientation
        if orientation and target is not None:
            kind = type(target)
            if kind is FixedHeading:  # (heading, 0, 0): no context needed
                theta_d, theta_d_dot, theta_d_ddot = target.heading, 0.0, 0.0
            else:
                s_ddot = 0.0 if at_end else target_acceleration(
                    nu, nu_dot_d, psi, psi_dot_d, s1_dot, self.target.k_s)
                theta_c_ddot = dkappa * s_dot ** 2 + kappa * s_ddot
                if kind is AlongPath:  # the path heading (plus offset) and its rates
                    theta_d = theta_c + target.offset
                    theta_d_dot, theta_d_ddot = theta_c_dot, theta_c_ddot
                else:
                    course = theta_m + beta
                    course_rate = r + beta_dot_d
                    cc, sc = math.cos(course), math.sin(course)
                    context = OrientationContext(
                        t, x, y, theta_m, r,
                        nu * cc, nu * sc,
                        nu_dot_d * cc - nu * course_rate * sc,
                        nu_dot_d * sc + nu * course_rate * cc,
                        theta_c, theta_c_dot, theta_c_ddot,
                    )
                    theta_d, theta_d_dot, theta_d_ddot = target.reference(context)
            r_dot_d = (theta_d_ddot + self.k1 * (theta_d_dot - r)
                       + self.k0 * (_PI - (_PI - (theta_d - theta_m)) % _TWO_PI))
            if not math.isfinite(r_dot_d):
                _check_finite("orientation", r_dot_d)
            info: dict[str, float] = {
                "delta": delta, "delta_dot": delta_dot, "nu_ref": nu_ref,
                "nu_dot_d": nu_dot_d, "beta_dot_d": beta_dot_d, "psi_dot_d": psi_dot_d,
                "theta_d": theta_d, "r_dot_d": r_dot_d,
            }
            # the tasks' targets are views of one new array (nothing writes to a task's
            # arrays); filled entry by entry, the same doubles as np.array of the floats
            targets = _empty(3)
            targets[2] = r_dot_d
        else:
            info = {
                "delta": delta, "delta_dot": delta_dot, "nu_ref": nu_ref,
                "nu_dot_d": nu_dot_d, "beta_dot_d": beta_dot_d, "psi_dot_d": psi_dot_d,
            }
            targets = _empty(2)
        targets[0] = nu_dot_d
        targets[1] = course_target
        cb = math.cos(beta)
        sb = math.sin(beta)
        if reuse:  # refill this law's own stack, tasks and S rows
            parts = self._reused.get(targets.size)
            if parts is None:
                parts = self._reused_parts(targets.size)
            stack, flat, speed_fields, course_fields, orientation_fields = parts
            flat[0] = cb
            flat[1] = sb
            flat[3] = -sb
            flat[4] = cb
            weights = self.weights
            speed_fields["target"] = targets[0:1]
            speed_fields["weight"] = weights[0]
            course_fields["target"] = targets[1:2]
            course_fields["weight"] = weights[1]
            if orientation_fields is not None:
                orientation_fields["target"] = targets[2:3]
                orientation_fields["weight"] = weights[2]
            record = stack.__dict__
            record["errors"] = errors
            record["finished"] = at_end and self.target.end == "stop"
            record["info"] = info
            return stack
        w_speed, w_course, w_orient = self.weights
        speed_task = _new(Task)
        speed_task.__dict__.update(name="speed", S=np.array([[cb, sb, 0.0]]),
                                   target=targets[0:1], priority=1, weight=w_speed)
        course_task = _new(Task)
        course_task.__dict__.update(name="course", S=np.array([[-sb, cb, 0.0]]),
                                    target=targets[1:2], priority=1, weight=w_course)
        if targets.size == 3:
            orientation_task = _new(Task)
            orientation_task.__dict__.update(name="orientation", S=_YAW_ROW,
                                             target=targets[2:3], priority=2, weight=w_orient)
            tasks: tuple[Task, ...] = (speed_task, course_task, orientation_task)
        else:
            tasks = (speed_task, course_task)
        stack = _new(TaskStack)
        stack.__dict__.update(tasks=tasks, law=self.name, errors=errors,
                              finished=at_end and self.target.end == "stop", info=info)
        return stack

    def __getstate__(self) -> dict[str, Any]:
        state = self.__dict__.copy()
        state["_reused"] = {}  # its task rows are views of one array: rebuilt at next use
        return state

    def _reused_parts(self, count: int) -> tuple[Any, ...]:
        """The stack that :meth:`_tasks` refills (``reuse=True``) for ``count`` tasks, made once.

        Its tasks' S rows are views of one array (the yaw row constant), so that a caller may
        take them as one (m, 3) array (varact.control.workspace); :meth:`_tasks` writes them
        through a memoryview of that array's buffer (the same doubles as item assignment, for
        less per-item overhead) and sets every other field at every step.
        """
        rows = np.zeros((count, 3))
        if count == 3:
            rows[2] = _YAW_ROW[0]
        tasks = tuple(Task._unchecked(name, rows[i:i + 1], rows[i, :1], priority, 1.0)
                      for i, (name, priority) in enumerate(
                          (("speed", 1), ("course", 1), ("orientation", 2))[:count]))
        stack = TaskStack._unchecked(tasks, self.name, None, False, {})
        fields = [task.__dict__ for task in tasks]
        parts = self._reused[count] = (stack, memoryview(rows.reshape(-1)), fields[0],
                                       fields[1], fields[2] if count == 3 else None)
        return parts

    def __repr__(self) -> str:
        return (f"LawC({self.target!r}, speed={self.speed!r}, k_nu={self.k_nu:g}, "
                f"k_psi={self.k_psi:g}, orientation={self.orientation!r})")
