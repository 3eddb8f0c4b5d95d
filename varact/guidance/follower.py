"""One object per mission: virtual-target state, law selection and the laws together.

:class:`PathFollower` is what a closed loop calls once per control step: it keeps the target's
arc length ``s``, asks a :class:`LawSelector` which law the current actuation allows, and
evaluates :class:`LawC` (with or without orientation) or :class:`LawCPrime` (with the forward
axis the selector found). When C' is impossible for the dynamics model (no preferential
direction) it uses :class:`LawVectoring` on the same axis: mode ``"vectoring"``.

Mode ``"none"`` only when nothing can be steered (no force, or every push tied to the same
moment). The follower then returns the *safe stop* tasks (law ``"none"``, never an empty stack
while some thruster works): ``slow-down`` ``(u_dot, v_dot) = -k_stop (u, v) + r (v, -u)`` (a
force opposing the velocity; ``r (v, -u)`` is the body-frame rate of a velocity that only
turns with the body) and ``hold-heading``
``r_dot = k0 wrap(theta_hold - theta) - k1 r`` (``theta_hold``: the heading when "none" was
entered), weighted by ``1 / scale^2`` (``k_stop U``, ``k0 pi``). ``slow-down`` is at priority 1:
for a body without damping or added-mass coupling the force an exact allocator then gives is
the projection of ``-k_stop m (u, v)`` on what the thrusters can do, so
``d|nu|^2/dt = -2 k_stop (e . nu)^2 <= 0`` (``e`` the attainable direction): the vehicle never
speeds up (damping only helps). ``hold-heading`` (priority 2) uses what is left, so the
heading is held when the thrusters allow it. Everything within the rate limits (the allocation
problem carries them). With no working thruster at all the stack is empty. A
closed loop that sees ``"none"`` knows the path is not being followed (``varact run`` exits with
status 3).

Unified law (``unified=True``): instead of switching, the tasks of law C and of the turning law
(C', or vectoring when C' is unavailable) go into one prioritised problem, weighted by a
continuous lateral authority ``lambda`` in [0, 1]: C's rows by ``lambda^2``, the turning law's
rows (named ``turn-...``) by ``(1 - lambda)^2``, on top of their own normalisation. Rows whose
factor is below 1e-6 are left out; the turning law's hard ``lateral`` row only when ``lambda``
is 0 (C needs lateral force). ``lambda = min(1, max(force_spread / spread_full,
lateral_ratio / ratio_full))`` with ``spread_full = 0.3`` (force directions about 33 deg apart
for two equal thrusters: full lateral authority) and ``ratio_full = 1`` (the weakest direction can
push what the path demands, the selector's ``capability_on``); the ratio term only with bounds.
Losing lateral thrust then hands the path gradually from the sideslip (C) to the yaw (C' or
vectoring). For ``lambda >= 0.999`` or ``<= 1e-3`` the blend is one law (the other's factor is
below 1e-6), and the follower runs exactly that law with its mode (C's, or C' / vectoring);
``"unified"`` in between; ``"none"`` when nothing can be steered, as in the switched follower.
``info["lambda"]`` holds the authority.

Default (``unified=True``): in the ramp comparison of ``tests/guidance/ramp_study.py``
(docs/laws-vectoring.md, "Switched or unified") the unified law is at least as good as the
switched selector for all three vehicles (seed AUV, twin propeller, crab3), so it is the default
everywhere; ``unified=False`` gives the switched selector (the source report's laws, one at a
time). ``"auto"`` blends only for models without a preferential direction (law C' unavailable
along body x and body y).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from varact._validation import as_finite_float, check_positive
from varact.errors import LawUnavailableError, ValidationError
from varact.guidance._state import unpack_state
from varact.guidance.approach import ApproachAngle
from varact.guidance.frenet import wrap_angle
from varact.guidance.law_c import LawC
from varact.guidance.law_c_prime import LawCPrime
from varact.guidance.law_vectoring import LawVectoring
from varact.guidance.orientation import OrientationTarget
from varact.guidance.paths.base import Path
from varact.guidance.selector import LawDecision, LawSelector, SwitchEvent
from varact.guidance.speed import SpeedReference, as_speed_reference
from varact.guidance.tasks import Task, TaskStack
from varact.guidance.virtual_target import VirtualTarget

__all__ = ["PathFollower"]


class PathFollower:
    """Guidance for one vehicle on one path, switching laws as the actuation changes.

    Parameters
    ----------
    path
        A :class:`~varact.guidance.paths.Path` (a :class:`VirtualTarget` is built with
        ``k_s`` and ``end``) or a ready :class:`VirtualTarget`.
    dynamics
        The vehicle's dynamics model (needed by law C').
    speed
        Speed reference [m/s] shared by both laws (default 1).
    orientation
        Optional orientation target for law C when the actuation has rank 3.
    approach
        Approach angle shared by both laws (default ``ApproachAngle()``).
    selector
        Law selector (default ``LawSelector()``).
    law_c_options, law_c_prime_options
        Extra keyword arguments for :class:`LawC` (``k_nu``, ``k_psi``, ``k1``, ``k0``, ...)
        and :class:`LawCPrime` (``k_u``, ``k1``, ``k0``, ...).
    k_s, end
        Virtual-target gain [1/s] and end behaviour when ``path`` is a path.
    law
        ``"auto"`` (default: the selector decides at every step), or ``"C"`` / ``"C'"`` /
        ``"vectoring"`` to force one law whatever the actuation (``"C"`` then keeps its
        orientation task).
    forward_axis
        Forward axis [rad] of a forced law C' (default 0).
    thruster_names
        Names used in the selector's reasons (default: the selector's own, else T1..Tn).
    vectoring_options
        Extra keyword arguments for :class:`LawVectoring` (``k_v``, ``k1``, ``k0``, ...).
    k_stop
        Deceleration gain [1/s] of the safe stop in mode ``"none"`` (default 0.5).
    unified
        ``True`` (default): blend the laws continuously instead of switching; ``False``:
        switch; ``"auto"``: blend only for models without a preferential direction (module
        docstring).

    Attributes
    ----------
    s : float | None
        Current target arc length [m] (None until :meth:`reset`).
    events : list[SwitchEvent]
        Law switches, including "C' unavailable for this model" ones.
    """

    def __init__(
        self,
        path: Path | VirtualTarget,
        dynamics: object,
        speed: float | SpeedReference = 1.0,
        orientation: OrientationTarget | None = None,
        approach: ApproachAngle | None = None,
        selector: LawSelector | None = None,
        law_c_options: Mapping[str, Any] | None = None,
        law_c_prime_options: Mapping[str, Any] | None = None,
        k_s: float = 1.0,
        end: str = "stop",
        law: str = "auto",
        forward_axis: float = 0.0,
        thruster_names: Sequence[str] | None = None,
        vectoring_options: Mapping[str, Any] | None = None,
        k_stop: float = 0.5,
        unified: bool | str = True,
    ):
        if isinstance(path, VirtualTarget):
            self.target = path
        elif isinstance(path, Path):
            self.target = VirtualTarget(path, k_s=k_s, end=end)
        else:
            raise ValidationError("path", "a Path or a VirtualTarget", path)
        self.dynamics = dynamics
        self.speed = as_speed_reference(speed)
        self.approach = approach if approach is not None else ApproachAngle()
        self.selector = selector if selector is not None else LawSelector()
        self.law_c = LawC(self.target, speed=self.speed, approach=self.approach,
                          orientation=orientation, **dict(law_c_options or {}))
        self._prime_options = dict(law_c_prime_options or {})
        self._prime: LawCPrime | None = None
        self._prime_failures: dict[float, str] = {}
        self.s: float | None = None
        self.events: list[SwitchEvent] = []
        self._mode: str | None = None
        self.decision: LawDecision | None = None
        if law not in ("auto", "C", "C'", "vectoring"):
            raise ValidationError("law", "'auto', 'C', \"C'\" or 'vectoring'", law)
        self.law = law
        self.forward_axis = as_finite_float("forward_axis", forward_axis)
        if law == "C'":  # fail now, with the explanation, rather than at the first step
            prime = self._law_c_prime(self.forward_axis)
            if not isinstance(prime, LawCPrime):
                raise LawUnavailableError(prime)
        self._last_A: NDArray[np.float64] | None = None
        self._last_values: list[list[float]] | None = None
        self._decided_for: NDArray[np.float64] | None = None
        self._authority_of: LawDecision | None = None
        self._turning_of: LawDecision | None = None
        self._turning: LawCPrime | LawVectoring | None = None
        self._authority = 0.0
        self._last_reason = ""
        self.thruster_names = None if thruster_names is None else list(thruster_names)
        self._vectoring_options = dict(vectoring_options or {})
        self._vectoring: LawVectoring | None = None
        self.k_stop = check_positive("k_stop", k_stop)
        if unified not in (True, False, "auto"):
            raise ValidationError("unified", "True, False or 'auto'", unified)
        self.unified = self._no_preferential_direction() if unified == "auto" else unified
        self.lateral_authority: float | None = None
        self._hold_heading: float | None = None
        self._forget_plan()

    @property
    def mode(self) -> str | None:
        """Current mode: ``"C+orientation"``, ``"C"``, ``"C'"``, ``"vectoring"`` or ``"none"``.

        None before the first step.
        """
        return self._mode

    @property
    def last_reason(self) -> str:
        """Why the current mode was entered."""
        return self._last_reason

    @classmethod
    def with_law(cls, law: LawC | LawCPrime | LawVectoring,
                 dynamics: object | None = None) -> PathFollower:
        """A follower that always runs the given law object (its target, gains, orientation)."""
        if isinstance(law, LawC):
            follower = cls(law.target, dynamics, speed=law.speed, approach=law.approach,
                           law="C")
            follower.law_c = law
            return follower
        if isinstance(law, LawCPrime):
            follower = cls(law.target, law.dynamics, speed=law.speed, approach=law.approach)
            follower._prime = law
            follower.law = "C'"
            follower.forward_axis = law.forward_axis
            return follower
        if isinstance(law, LawVectoring):
            follower = cls(law.target, law.dynamics, speed=law.speed, approach=law.approach,
                           law="vectoring", forward_axis=law.forward_axis)
            follower._vectoring = law
            return follower
        raise ValidationError("law", "a LawC, LawCPrime or LawVectoring", law)

    def reset(self, state: ArrayLike, s: float | None = None) -> float:
        """Start a mission: the target at ``s`` or at the point closest to the vehicle."""
        self.s = self.target.start(state) if s is None else as_finite_float("s", s)
        self.selector.reset()
        self.events.clear()
        self._mode = None
        self._last_A = None
        self._decided_for = None
        self.decision = None
        self._turning_of = None
        self._hold_heading = None
        self._forget_plan()
        return self.s

    def _forget_plan(self) -> None:
        """Drop the plan of :meth:`_step_tasks` (see :meth:`_set_plan`)."""
        self._plan: LawDecision | None = None
        self._plan_mode: str | None = None
        self._plan_law: LawC | LawCPrime | LawVectoring | None = None
        self._plan_law_setting: str | None = None
        self._plan_orientation: OrientationTarget | None = None
        self._plan_checked: LawDecision | None = None
        self._plan_blends = False

    def _set_plan(self, decision: LawDecision, mode: str,
                  law: LawC | LawCPrime | LawVectoring) -> None:
        """Let :meth:`_step_tasks` run ``law`` alone while ``decision`` stays the decision.

        For a decision whose lateral authority keeps it out of the unified blend whatever
        ``unified`` and ``law`` are, :meth:`_evaluate` takes the same switched branch at every
        step, and after its first pass (the mode recorded, the held heading cleared) that
        branch only calls the law's ``_tasks``. The plan holds while the decision, the mode,
        the law object (``law_c``, the C' or the vectoring law the follower keeps), the
        ``law`` setting and, for law C, its orientation target are the same; a new decision,
        :meth:`reset` and :meth:`safe_stop` drop it. A C' plan whose law fails at a state
        (vectoring for that step) is taken again once C' succeeds.
        """
        if decision is not self._plan_checked:
            self._plan_checked = decision
            lam = self._authority if decision is self._authority_of \
                else self.authority(decision.measures)
            self._plan_blends = 1e-3 < lam < 0.999 \
                and decision.measures.get("turn_spread", 0.0) > 1e-9
        if self._plan_blends:
            self._plan = None
            return
        self._plan = decision
        self._plan_mode = mode
        self._plan_law = law
        self._plan_law_setting = self.law
        self._plan_orientation = law.orientation if isinstance(law, LawC) else None

    def _run_plan(self, t: float, values: list[float], A: NDArray[np.float64]
                  ) -> TaskStack | None:
        """The stack of a C' or vectoring plan (:meth:`_set_plan`), or None if it does not hold.

        A law-C plan runs in :meth:`_step_tasks` itself.
        """
        law = self._plan_law
        mode = self._plan_mode
        if mode == "C'":
            if law is not self._prime or self.law != self._plan_law_setting:
                return None
            try:
                return law._tasks(t, values, self.s, A)
            except LawUnavailableError:  # the full evaluation takes vectoring at this state
                return None
        if mode == "vectoring":
            if law is not self._vectoring or self.law != self._plan_law_setting:
                return None
            return law._tasks(t, values, self.s, A)
        return None  # a law-C plan whose law object or orientation target changed

    def _law_c_prime(self, forward_axis: float) -> LawCPrime | str:
        """The C' law for this axis, or the reason it is unavailable."""
        if self._prime is not None and self._prime.forward_axis == forward_axis:
            return self._prime
        failure = self._prime_failures.get(forward_axis)
        if failure is not None:
            return failure
        try:
            self._prime = LawCPrime(self.target, self.dynamics, forward_axis, speed=self.speed,
                                    approach=self.approach, **self._prime_options)
        except LawUnavailableError as error:
            self._prime_failures[forward_axis] = str(error)
            return str(error)
        return self._prime

    def _law_vectoring(self, forward_axis: float) -> LawVectoring:
        """The vectoring law for this axis (built once per axis)."""
        law = self._vectoring
        if law is None or law.forward_axis != forward_axis:
            if law is not None and self.law == "vectoring":
                law = law.with_forward_axis(forward_axis)
            else:
                law = LawVectoring(self.target, self.dynamics, forward_axis, speed=self.speed,
                                   approach=self.approach, **self._vectoring_options)
            self._vectoring = law
        return law

    def safe_stop(self, t: float, state: ArrayLike, A: ArrayLike, reason: str) -> TaskStack:
        """The tasks of mode ``"none"``: slow down and hold the heading (module docstring)."""
        self._forget_plan()
        x, y, theta, u, v, r = (float(value) for value in np.asarray(state, dtype=float))
        if self._hold_heading is None:
            self._hold_heading = theta
        errors = self.target.errors(state, self.s)
        info = {"reason": reason, "theta_d": self._hold_heading}
        matrix = np.asarray(A, dtype=float)
        if not matrix.size or float(np.abs(matrix).max()) <= 0.0:
            return TaskStack((), "none", errors, False, info)
        k1, k0 = self.law_c.k1, self.law_c.k0
        speed_scale = self.k_stop * max(abs(float(self.speed(t)[0])), 1e-3)
        heading_scale = k0 * np.pi
        r_dot = k0 * wrap_angle(self._hold_heading - theta) - k1 * r
        tasks = (
            Task._trusted("slow-down", np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]),
                          np.array([-self.k_stop * u + r * v, -self.k_stop * v - r * u]), 1,
                          1.0 / speed_scale ** 2),
            Task._trusted("hold-heading", np.array([[0.0, 0.0, 1.0]]), np.array([r_dot]), 2,
                          1.0 / heading_scale ** 2),
        )
        return TaskStack(tasks, "none", errors, False, info)

    def _record(self, t: float, mode: str, reason: str) -> None:
        if mode != self._mode:
            self.events.append(SwitchEvent(t, self._mode, mode, reason))
            self._mode = mode
            self._last_reason = reason

    def demand(self, t: float) -> float:
        """Horizontal force [N] the path needs at the target: ``m U^2 |kappa| + |drag at U|``.

        ``m`` is the larger of the surge and sway inertia, ``U`` the speed reference, ``kappa``
        the path curvature at the target and the drag the planar part of the model's bias
        moving straight ahead at ``U``. What the capability check of the selector compares the
        thrusters' weakest horizontal direction with.
        """
        speed = float(self.speed(t)[0])
        kappa = 0.0
        if self.s is not None:
            try:
                kappa = abs(float(self.target.path.curvature(self.s)))
            except (ValueError, AttributeError):  # pragma: no cover - paths always have it
                kappa = 0.0
        M = getattr(self.dynamics, "M", None)
        if type(M) is np.ndarray and M.ndim == 2:
            mass = float(max(abs(M[0, 0]), abs(M[1, 1])))  # M[0][0], M[1][1] without views
        else:
            mass = 0.0 if M is None else float(max(abs(M[0][0]), abs(M[1][1])))
        drag = 0.0
        bias = getattr(self.dynamics, "bias", None)
        if bias is not None:
            n = np.asarray(bias(np.array([0.0, 0.0, 0.0, speed, 0.0, 0.0])), dtype=float)
            drag = float(np.hypot(n[0], n[1]))
        return mass * speed * speed * kappa + drag

    def _decide(self, t: float, A: ArrayLike, lower: ArrayLike | None,
                upper: ArrayLike | None, checked: bool = False) -> LawDecision:
        """The selector's decision, or the forced law; reused while A does not change.

        ``checked``: ``t`` is a finite float, ``A`` a finite float array (3, n) and ``lower``,
        ``upper`` checked (n,) bounds (the controller's per-step call): the selector then
        skips its input checks (:meth:`LawSelector._select_checked`).
        """
        self._decided_for = None
        matrix = np.asarray(A, dtype=float)
        if self.decision is not None and self._last_A is not None \
                and matrix.shape == self._last_A.shape and matrix.tolist() == self._last_values:
            return self.decision  # (tolist: the same entries, as np.array_equal; NaN never)
        kept = matrix.copy()
        if self.law in ("C'", "vectoring"):
            decision = LawDecision("C'", False, self.forward_axis, {},
                                   f"law {self.law} forced")
        elif self.law == "auto":
            bounded = lower is not None and upper is not None
            demand = self.demand(t) if bounded else None
            selector = self.selector
            if checked and type(selector).select is LawSelector.select \
                    and (demand is None or 0.0 <= demand < math.inf):
                decision = selector._select_checked(t, matrix, lower if bounded else None,
                                                    upper if bounded else None, demand,
                                                    self.thruster_names, kept)
            else:
                decision = selector.select(t, matrix, lower, upper, demand,
                                           self.thruster_names)
        elif self.law == "C":
            orientation = self.law_c.orientation is not None
            decision = LawDecision("C", orientation, None, {}, "law C forced")
        self._last_A = kept
        self._last_values = kept.tolist()
        self.decision = decision
        return decision

    def tasks(self, t: float, state: ArrayLike, A: ArrayLike, lower: ArrayLike | None = None,
              upper: ArrayLike | None = None) -> TaskStack:
        """Select the law for actuation ``A`` (3 x n) and evaluate it at ``state``."""
        if self.s is None:
            self.reset(state)
        decision = self._decide(t, A, lower, upper)
        return self._evaluate(t, state, None, A, lower, upper, decision)

    def _step_tasks(self, t: float, state: NDArray[np.float64], values: list[float],
                    A: NDArray[np.float64], lower: NDArray[np.float64],
                    upper: NDArray[np.float64], reuse: bool = False) -> TaskStack:
        """:meth:`tasks` for a caller that owns ``A`` and never changes it in place.

        The controller's per-step path: ``state`` is a checked float array (6,) and
        ``values`` its six floats, ``t`` a finite float, and ``A`` a read-only array the
        caller replaces (never writes) when the efficiencies change, so the same object means
        the same matrix and the decision is reused without comparing the entries.

        ``reuse``: the caller keeps nothing of the stack beyond this step and reads only
        ``tasks`` (name, S, target, priority, weight), ``errors``, ``finished`` and ``info``;
        law C then refills the same stack and task objects (and its S rows) in place instead
        of building new ones (the targets and ``info`` stay new arrays and dicts each step).
        """
        if self.s is None:
            self.reset(state)
        decision = self.decision
        if decision is None or A is not self._decided_for:
            decision = self._decide(t, A, lower, upper, True)
            self._decided_for = A
        elif decision is self._plan and self._mode == self._plan_mode:  # (_set_plan)
            law = self._plan_law
            if law is self.law_c and law.orientation is self._plan_orientation:  # law C
                x, y, theta_m, u, v, r = values
                return law._tasks(t, x, y, theta_m, u, v, r, self.s, decision.orientation,
                                  reuse)
            stack = self._run_plan(t, values, A)
            if stack is not None:
                return stack
        return self._evaluate(t, state, values, A, lower, upper, decision, reuse)

    def _evaluate(self, t: float, state: ArrayLike, values: list[float] | None, A: ArrayLike,
                  lower: ArrayLike | None, upper: ArrayLike | None,
                  decision: LawDecision, reuse: bool = False) -> TaskStack:
        """Evaluate the law of ``decision`` at ``state`` (the rest of :meth:`tasks`).

        ``values``: the state as six checked floats (and ``t`` a checked float), or None when
        they still have to be checked.
        """
        if self.unified and self.law == "auto" and decision.law != "none":
            if decision is self._authority_of:
                lam = self.lateral_authority = self._authority
            else:
                lam = self.lateral_authority = self.authority(decision.measures)
                self._authority_of, self._authority = decision, lam
            if 1e-3 < lam < 0.999 and decision.measures.get("turn_spread", 0.0) > 1e-9:
                self._hold_heading = None
                if values is None:
                    t = as_finite_float("t", t)
                    values = unpack_state(state)
                return self._unified_tasks(t, values, A, lower, upper, decision, lam)
            # at the ends the unified law is exactly one of the laws: the switched path below
        if decision.law == "C":
            self._hold_heading = None
            law_c = self.law_c
            mode = "C+orientation" if decision.orientation and law_c.orientation is not None \
                else "C"
            if mode != self._mode:
                self._record(t, mode, decision.reason)
            self._set_plan(decision, mode, law_c)
            if values is None:
                t = as_finite_float("t", t)
                values = unpack_state(state)
            x, y, theta_m, u, v, r = values
            return law_c._tasks(t, x, y, theta_m, u, v, r, self.s, decision.orientation,
                                reuse)
        if decision.law == "C'":
            self._hold_heading = None
            if values is None:
                t = as_finite_float("t", t)
                values = unpack_state(state)
            if self.law != "vectoring":
                law = self._law_c_prime(decision.forward_axis)
                if isinstance(law, LawCPrime):
                    try:
                        stack = law._tasks(t, values, self.s, A)
                    except LawUnavailableError as error:
                        why = str(error)
                    else:
                        if self._mode != "C'":  # (_record; the reason is built when read)
                            self._record(t, "C'", decision.reason)
                        self._set_plan(decision, "C'", law)
                        return stack
                else:
                    why = law
                planned = isinstance(law, str)  # C' unavailable on this axis, not at a state
            else:
                why = None
                planned = True
            vectoring = self._law_vectoring(decision.forward_axis)
            if self._mode != "vectoring":  # (_record)
                reason = decision.reason if why is None else (
                    f"{decision.reason}. Law C' is unavailable ({why}); the heading points "
                    f"the force axis where the path needs force instead (law vectoring)")
                self._record(t, "vectoring", reason)
            if planned:
                self._set_plan(decision, "vectoring", vectoring)
            return vectoring._tasks(t, values, self.s, A)
        self._record(t, "none", decision.reason)
        return self.safe_stop(t, state, A, decision.reason)

    #: force spread and capability ratio at which the unified law gives C full weight
    SPREAD_FULL = 0.3
    RATIO_FULL = 1.0

    def _no_preferential_direction(self) -> bool:
        """True when law C' is unavailable along body x and along body y for the model."""
        if self.dynamics is None or not hasattr(self.dynamics, "bias_jacobian"):
            return False
        return all(not isinstance(self._law_c_prime(axis), LawCPrime)
                   for axis in (0.0, 0.5 * np.pi))

    def authority(self, measures: Mapping[str, float]) -> float:
        """The continuous lateral authority ``lambda`` in [0, 1] (module docstring)."""
        value = measures.get("force_spread", 0.0) / self.SPREAD_FULL
        ratio = measures.get("lateral_ratio")
        if ratio is not None:
            value = max(value, ratio / self.RATIO_FULL)
        return float(min(1.0, max(0.0, value)))

    def _turning_law(self, A: NDArray[np.float64], lower: ArrayLike | None,
                     upper: ArrayLike | None) -> LawCPrime | LawVectoring:
        from varact.guidance.selector import forward_axis

        previous = None
        for law in (self._prime, self._vectoring):
            if law is not None:
                previous = law.forward_axis
        try:
            alpha = forward_axis(A, lower, upper, previous)
        except ValueError:  # pragma: no cover - A was validated by the selector
            alpha = 0.0 if previous is None else previous
        if previous is not None and abs(wrap_angle(alpha - previous)) < 1e-6:
            alpha = previous
        law = self._law_c_prime(alpha)
        if isinstance(law, LawCPrime):
            return law
        return self._law_vectoring(alpha)

    def _unified_tasks(self, t: float, values: tuple[float, ...] | list[float], A: ArrayLike,
                       lower: ArrayLike | None, upper: ArrayLike | None,
                       decision: LawDecision, lam: float | None = None) -> TaskStack:
        """The blended stack (module docstring) from a checked time and state (floats).

        ``lam``: the decision's lateral authority when the caller has it (:meth:`authority`).
        """
        matrix = np.asarray(A, dtype=float)
        if lam is None:
            lam = self.authority(decision.measures)
        self.lateral_authority = lam
        c_factor, turn_factor = lam * lam, (1.0 - lam) ** 2
        tasks: list[Task] = []
        info: dict[str, Any] = {"lambda": lam}
        base: TaskStack | None = None
        make = Task._unchecked  # the laws' targets are checked already
        if c_factor > 1e-6:
            stack_c = self.law_c._tasks(t, *values, self.s, decision.orientation)
            base = stack_c
            info.update(stack_c.info)
            for task in stack_c.tasks:
                factor = c_factor if task.priority == 1 else 1.0
                tasks.append(make(task.name, task.S, task.target, task.priority,
                                  task.weight * factor))
        if turn_factor > 1e-6 and decision.law in ("C", "C'") and \
                decision.measures.get("turn_spread", 0.0) > 1e-9:
            if self._turning_of is decision:  # same actuation: same law as last step
                turning = self._turning
            else:
                turning = self._turning_law(matrix, lower, upper)
                self._turning_of, self._turning = decision, turning
            lateral = matrix if lam == 0.0 else None
            try:
                stack_turn = turning._tasks(t, values, self.s, lateral)
            except LawUnavailableError:  # C' lost its factor at this state: vectoring
                turning = self._law_vectoring(turning.forward_axis)
                stack_turn = turning._tasks(t, values, self.s, lateral)
            if base is None:
                base = stack_turn
                info.update(stack_turn.info)
            info["turning_law"] = turning.name
            for task in stack_turn.tasks:
                if task.priority == 0:
                    tasks.append(task)
                    continue
                tasks.append(make(f"turn-{task.name}", task.S, task.target, task.priority,
                                  task.weight * turn_factor))
        if base is None:  # rank 2 forces, no turning authority and lambda ~ 0: C anyway
            base = self.law_c._tasks(t, *values, self.s, decision.orientation)
            tasks = list(base.tasks)
            info.update(base.info)
        info["lambda"] = lam
        if self._mode != "unified":
            self._record(t, "unified", f"{decision.reason} (unified law: lateral authority "
                                       f"{lam:.2f}, the path shared between the sideslip and "
                                       f"the yaw)")
        return TaskStack._unchecked(tuple(tasks), "unified", base.errors, base.finished, info)

    def advance(self, state: ArrayLike, dt: float, s_dot: float | None = None) -> bool:
        """Move the target one control step ``dt`` [s] (explicit Euler at ``state``).

        ``s_dot``: the target speed already computed at ``(state, s)`` (e.g.
        ``stack.errors.s_dot`` of this step's tasks), to avoid evaluating the errors twice.

        Returns whether the target is at the end of an open path (what happens then is the
        target's ``end`` behaviour: the next task stack says ``finished`` for ``"stop"``).
        """
        if self.s is None:
            self.reset(state)
        self.s, reached = self.target.advance(state, self.s, dt, s_dot)
        return reached

    def _advance(self, dt: float, s_dot: float) -> bool:
        """:meth:`advance` for the controller's per-step path.

        ``dt`` > 0 checked, ``s`` set, ``s_dot`` this step's finite target speed.
        """
        self.s, reached = self.target._advance(self.s, dt, s_dot)
        return reached

    def __repr__(self) -> str:
        return f"PathFollower({self.target!r}, s={self.s}, mode={self._mode})"
