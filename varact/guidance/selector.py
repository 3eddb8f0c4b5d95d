"""Choosing the guidance law from what the current actuation can do.

The selector looks at ``A = A' diag(d)`` (3 x n, efficiencies included, torque row divided by
a length scale ``L`` so that every entry is a force) and, when thrust bounds and a demand are
given, at what the thrusters can deliver within their bounds.

Shape measures (dimensionless, between 0 and 1)
-----------------------------------------------
Each is a ratio of singular values, so multiplying every efficiency by the same factor leaves
it unchanged (a uniformly weakened vehicle keeps its law while it can still do the job); a
single thruster that weakens relative to the others lowers it, in proportion.

``force_spread`` = sigma_2 / sigma_1 of the force rows ``A[:2]``.
    How well the thrusters can push in *every* horizontal direction. 1: as well sideways as
    forward (three crab thrusters, or two perpendicular equal ones); 0: every working thruster
    pushes along one direction. Two equal thrusters at angle phi give ``tan(phi / 2)``
    (phi <= 90 deg), so the default threshold 0.1 means "force directions at least 11 deg
    apart" (off again below 0.05, 6 deg). This is the report's condition 13 (two working
    non-colinear thrusters) made scale-free: law C needs it.
``rank3_spread`` = sigma_3 / sigma_1 of ``[A[:2]; A[2] / L]``.
    Whether forces and the moment can be set independently (rank 3). 0: some combination of
    surge, sway and yaw cannot be produced. Needed for the optional orientation task of law C.
    Same thresholds.
``turn_spread`` = sigma_2 / sigma_1 of ``[e^T A[:2]; A[2] / L]`` with ``e`` the dominant
    force direction (:func:`forward_axis`). Whether the thrusters that push along ``e`` can
    also turn the vehicle independently: 0 when they all push along one *line* (pushing
    always comes with the same moment), 1 when an equal pair sits at arm ``L`` either side of
    the axis. The report's condition 24: law C' (or the vectoring law when C' is unavailable
    for the model) needs it. Same thresholds.

Capability (physical units, only with bounds)
---------------------------------------------
``lateral_capability`` [N] = ``min_e max_{lower <= f <= upper} e^T A[:2] f`` over horizontal
    unit directions ``e`` (72 directions, 5 deg apart): the largest force the thrusters can
    produce in their *weakest* horizontal direction. ``lateral_ratio`` = it divided by the
    ``demand`` [N] (the force the path needs, :meth:`PathFollower` passes
    ``m U^2 |kappa| + |drag at U|``). A ratio >= 1 (default ``capability_on``) means the weak
    thrusters can still deliver what law C needs even if they are weak *relative* to the others:
    law C is kept as long as the force rows have rank 2 at all (``force_spread > 1e-9``) and the
    ratio stays above ``capability_off`` (0.5). Without bounds or demand only the shape
    measures decide.

Decision
--------
- law C if ``force_spread`` is on, or the force rows have rank 2 and ``lateral_ratio`` is on;
  with an orientation task if ``rank3_spread`` is on as well;
- else law C' along ``e`` if ``turn_spread`` is on (the follower falls back to the vectoring
  law when the dynamics model has no preferential direction, see :mod:`law_vectoring`);
- else, when a measure is small but not zero (above ``RANK_FLOOR`` = 1e-9, round-off), the law
  it belongs to (C before C'): weak authority is used as far as it goes, never dropped;
- else ``"none"``: nothing can be steered (no force at all, or the force always comes with the
  same moment).

Each flag turns on above its ``on`` threshold and off again only below a lower ``off`` threshold
(hysteresis), so an efficiency that drifts or jitters around a threshold does not make the law
chatter. Every change is recorded as a :class:`SwitchEvent` whose reason says, in words, which
thrusters are lost or weak (by their names, or T1..Tn) and what the others can still do.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from varact._validation import as_finite_array, as_finite_float, check_positive
from varact.errors import ValidationError
from varact.guidance._svd import reduced_svd, singular_values
from varact.guidance.frenet import wrap_angle

__all__ = ["LawDecision", "LawSelector", "SwitchEvent", "actuation_measures", "forward_axis",
           "lateral_capability"]

#: mode labels used in decisions and events
MODES = ("C+orientation", "C", "C'", "vectoring", "none")

#: below this a singular-value ratio counts as exactly rank deficient (round-off)
RANK_FLOOR = 1e-9

#: a thruster whose column is weaker than this fraction of the strongest one is called "weak"
WEAK_FRACTION = 0.1

# the reductions behind ndarray.sum / .min / .max, called without their Python wrappers
# (the same ufunc reductions, so the same results)
_SUM = np.add.reduce
_MIN = np.minimum.reduce
_MAX = np.maximum.reduce

_DIRECTIONS = np.linspace(0.0, 2.0 * math.pi, 72, endpoint=False)
_UNIT = np.stack([np.cos(_DIRECTIONS), np.sin(_DIRECTIONS)])  # (2, 72)


@dataclass(frozen=True, slots=True)
class SwitchEvent:
    """A change of guidance law.

    Attributes
    ----------
    time
        [s].
    previous
        Mode before (``None`` for the first selection): ``"C+orientation"``, ``"C"``,
        ``"C'"``, ``"vectoring"`` or ``"none"``.
    new
        Mode after.
    reason
        Why, in words: which thrusters are lost or weak and what the others can still do.
    """

    time: float
    previous: str | None
    new: str
    reason: str


@dataclass(frozen=True, slots=True)
class LawDecision:
    """What the selector decided for the current actuation.

    Attributes
    ----------
    law
        ``"C"``, ``"C'"`` or ``"none"`` (the follower may turn ``"C'"`` into ``"vectoring"``).
    orientation
        Whether an orientation task is achievable (law C with rank-3 actuation).
    forward_axis
        Body angle of the forward axis [rad] for law C' (None otherwise).
    measures
        ``force_spread``, ``rank3_spread``, ``turn_spread`` (module docstring) and, with
        bounds, ``lateral_capability`` [N] and ``lateral_ratio``.
    reason
        Explanation, in words. The selector's decisions build it when it is first read (most
        are never explained: the text matters when the law changes), from values kept at the
        decision, so it is the same text whenever it is read.
    """

    law: str
    orientation: bool
    forward_axis: float | None
    measures: dict[str, float] = field(default_factory=dict)
    reason: str = ""
    #: (function, arguments) that write ``reason`` when it is first read (the selector's
    #: decisions: most are never explained, so the text is built only when asked for)
    _explain: tuple[Callable[..., str], tuple[Any, ...]] | None = field(
        default=None, init=False, repr=False, compare=False)

    @classmethod
    def _explained_later(cls, law: str, orientation: bool, forward_axis: float | None,
                         measures: dict[str, float], function: Callable[..., str],
                         arguments: tuple[Any, ...]) -> LawDecision:
        """A decision whose ``reason`` is ``function(*arguments)``, built on first read.

        ``arguments`` must be values that do not change afterwards (copies, floats, tuples).
        """
        decision = cls.__new__(cls)
        setter = object.__setattr__
        setter(decision, "law", law)
        setter(decision, "orientation", orientation)
        setter(decision, "forward_axis", forward_axis)
        setter(decision, "measures", measures)
        setter(decision, "_explain", (function, arguments))
        return decision  # the slot "reason" stays empty: __getattr__ fills it

    def __getattr__(self, name: str) -> Any:
        # only called when normal lookup fails: the empty "reason" slot of _explained_later
        if name == "reason":
            explain = self._explain
            if explain is not None:
                text = explain[0](*explain[1])
                object.__setattr__(self, "reason", text)
                object.__setattr__(self, "_explain", None)
                return text
        raise AttributeError(f"{type(self).__name__!r} object has no attribute {name!r}")

    @property
    def mode(self) -> str:
        """``"C+orientation"``, ``"C"``, ``"C'"`` or ``"none"``."""
        if self.law == "C" and self.orientation:
            return "C+orientation"
        return self.law

    @property
    def can_follow(self) -> bool:
        """False when nothing can be steered: the path cannot be followed."""
        return self.law != "none"


def _spread(rows: NDArray[np.float64], index: int) -> float:
    """sigma_index / sigma_1 of ``rows`` (0 when it has fewer singular values or is zero)."""
    if rows.shape[1] <= index:
        return 0.0
    values = singular_values(rows).tolist()
    if values[0] <= 0.0 or len(values) <= index:
        return 0.0
    return values[index] / values[0]


def forward_axis(A: ArrayLike, lower: ArrayLike | None = None,
                 upper: ArrayLike | None = None, previous: float | None = None) -> float:
    """Return the body angle [rad] of the dominant force direction of ``A`` (3 x n).

    The axis is the principal direction of the force rows ``A[:2]``. Its sign is the
    direction in which the thrusters can push harder: with bounds, the larger of
    ``sum_i max(upper_i p_i, lower_i p_i)`` for ``+e`` and ``-e`` (``p_i = e . A[:2, i]``);
    without, the sign of ``sum_i p_i``. On a tie, the side of ``previous`` is kept, else the
    one with ``cos(alpha) > 0`` (then ``sin(alpha) > 0``).
    """
    matrix = as_finite_array("A", A, (3, None))
    low = high = None
    if lower is not None and upper is not None:
        low = as_finite_array("lower", lower, (matrix.shape[1],), allow_inf=True)
        high = as_finite_array("upper", upper, (matrix.shape[1],), allow_inf=True)
    return _forward_axis(matrix, low, high, previous)


def _forward_axis(matrix: NDArray[np.float64], low: NDArray[np.float64] | None,
                  high: NDArray[np.float64] | None, previous: float | None,
                  left: NDArray[np.float64] | None = None) -> float:
    """:func:`forward_axis` of a checked ``matrix`` and bounds.

    ``left``: the left singular vectors of ``matrix[:2]`` when the caller has them.
    """
    forces = matrix[:2]
    if left is None:
        left, _, _ = reduced_svd(forces)
    e = left[:, 0]
    push = e @ forces
    if low is not None and high is not None:
        ahead = float(_SUM(np.maximum(high * push, low * push)))
        astern = float(_SUM(np.maximum(-high * push, -low * push)))
        preference = ahead - astern
        scale = abs(ahead) + abs(astern)
    else:
        preference = float(_SUM(push))
        scale = float(_SUM(np.abs(push)))
    if abs(preference) <= 1e-9 * max(scale, 1e-300):
        if previous is not None:
            preference = math.cos(previous) * e[0] + math.sin(previous) * e[1]
        else:
            preference = e[0] if abs(e[0]) > 1e-12 else e[1]
    if preference < 0:
        e = -e
    return wrap_angle(math.atan2(e[1], e[0]))


def lateral_capability(A: ArrayLike, lower: ArrayLike, upper: ArrayLike) -> float:
    """Largest force [N] the thrusters can produce in their weakest horizontal direction.

    ``min_e max_{lower <= f <= upper} e^T A[:2] f`` over 72 unit directions ``e`` (the support
    function of the attainable force set, evaluated in closed form per direction: each thruster
    at the bound that helps). Negative when some direction cannot be pushed at all.
    """
    matrix = as_finite_array("A", A, (3, None))
    n = matrix.shape[1]
    low = as_finite_array("lower", lower, (n,), allow_inf=True)
    high = as_finite_array("upper", upper, (n,), allow_inf=True)
    return _lateral_capability(matrix, low, high)


def _lateral_capability(matrix: NDArray[np.float64], low: NDArray[np.float64],
                        high: NDArray[np.float64]) -> float:
    """:func:`lateral_capability` of a checked ``matrix`` and bounds."""
    along = _UNIT.T @ matrix[:2]  # (72, n)
    support = _SUM(np.maximum(along * high, along * low), 1)
    return float(_MIN(support))


def actuation_measures(A: ArrayLike, length_scale: float = 1.0) -> dict[str, float]:
    """Return the three shape measures of ``A`` (3 x n): see the module docstring.

    ``force_spread``, ``rank3_spread`` and ``turn_spread``, dimensionless in [0, 1], with the
    torque row divided by ``length_scale`` [m]. Unchanged when ``A`` is multiplied by a
    positive number.
    """
    matrix = as_finite_array("A", A, (3, None))
    scale = check_positive("length_scale", length_scale)
    return _measures(matrix, scale)


_DIVISORS: dict[float, NDArray[np.float64]] = {}


def _row_divisor(scale: float) -> NDArray[np.float64]:
    """The column ``(1, 1, scale)`` (3, 1), kept per scale (read-only)."""
    divisor = _DIVISORS.get(scale)
    if divisor is None:
        if len(_DIVISORS) > 64:
            _DIVISORS.clear()
        divisor = np.array([[1.0], [1.0], [scale]])
        divisor.setflags(write=False)
        _DIVISORS[scale] = divisor
    return divisor


def _measures(matrix: NDArray[np.float64], scale: float) -> dict[str, float]:
    """:func:`actuation_measures` of a checked ``matrix`` (3 x n) and ``scale`` > 0."""
    return _measures_and_left(matrix, scale)[0]


def _measures_and_left(matrix: NDArray[np.float64], scale: float
                       ) -> tuple[dict[str, float], NDArray[np.float64] | None]:
    """:func:`_measures` and the left singular vectors of ``matrix[:2]`` (None for n = 1).

    One SVD of the force rows gives both their spread and the forward axis (and the caller
    can reuse it for :func:`_forward_axis`).
    """
    scaled = matrix / _row_divisor(scale)  # the torque row / scale (x / 1.0 is exact)
    forces = matrix[:2]
    if forces.shape[1] > 1:
        left, values, _ = reduced_svd(forces)
        first, second = values.tolist()
        force_spread = 0.0 if first <= 0.0 else second / first
    else:
        left, force_spread = None, 0.0
    rank3 = _spread(scaled, 2)
    if np.count_nonzero(forces):  # np.abs(forces).max() > 0.0 for finite entries
        alpha = _forward_axis(matrix, None, None, None, left)
        rows = np.empty((2, matrix.shape[1]))  # [cos(alpha) A[0] + sin(alpha) A[1]; scaled[2]]
        along = rows[0]
        np.multiply(math.cos(alpha), matrix[0], out=along)
        along += math.sin(alpha) * matrix[1]
        rows[1] = scaled[2]
        turn = _spread(rows, 1)
    else:
        turn = 0.0
    return {"force_spread": force_spread, "rank3_spread": rank3, "turn_spread": turn}, left


def _names(n: int, names: Sequence[str] | None) -> list[str]:
    if names is None or len(names) != n:
        return [f"T{i + 1}" for i in range(n)]
    return [str(name) if name else f"T{i + 1}" for i, name in enumerate(names)]


def _thruster_status(A: NDArray[np.float64], names: list[str]) -> str:
    """"T1 lost, T2 at 4 % of the strongest" (empty when every thruster is at full strength)."""
    strength = np.hypot(np.hypot(A[0], A[1]), A[2])
    top = float(strength.max()) if strength.size else 0.0
    if top <= 0.0:
        return "every thruster lost"
    parts = []
    for name, value in zip(names, strength, strict=True):
        fraction = value / top
        if fraction <= 1e-12:
            parts.append(f"{name} lost")
        elif fraction < WEAK_FRACTION:
            parts.append(f"{name} at {100 * fraction:.2g} % of the strongest")
    return ", ".join(parts)


class LawSelector:
    """Pick law C, C' or none from the actuation matrix, with hysteresis.

    Parameters
    ----------
    on_threshold
        A shape measure must exceed this to switch its condition on (default 0.1, "force
        directions at least 11 deg apart" for two equal thrusters).
    off_threshold
        ... and fall below this to switch it off again (default 0.05); must be
        < ``on_threshold``.
    length_scale
        [m] dividing the torque row; default: the largest torque arm of the first matrix seen
        (a property of the geometry, not of the efficiencies).
    capability_on, capability_off
        Thresholds of ``lateral_ratio`` = lateral capability / demand (default 1 and 0.5): law C
        is kept with thrusters weak relative to the others while they can deliver
        ``capability_on`` times the demand, and given up when they fall below
        ``capability_off`` times it.
    thruster_names
        Names used in the reasons (default T1..Tn, 1-based).

    Attributes
    ----------
    events : list[SwitchEvent]
        Every change, including the first selection (``previous = None``).
    current : LawDecision | None
        The last decision.
    """

    def __init__(self, on_threshold: float = 0.1, off_threshold: float = 0.05,
                 length_scale: float | None = None, capability_on: float = 1.0,
                 capability_off: float = 0.5, thruster_names: Sequence[str] | None = None):
        self.on_threshold = check_positive("on_threshold", on_threshold)
        self.off_threshold = check_positive("off_threshold", off_threshold)
        if self.off_threshold >= self.on_threshold:
            raise ValidationError("off_threshold", f"a value < on_threshold = {on_threshold:g}",
                                  off_threshold, "Hysteresis needs off < on.")
        self.capability_on = check_positive("capability_on", capability_on)
        self.capability_off = check_positive("capability_off", capability_off)
        if self.capability_off >= self.capability_on:
            raise ValidationError("capability_off",
                                  f"a value < capability_on = {capability_on:g}",
                                  capability_off, "Hysteresis needs off < on.")
        self.length_scale = None if length_scale is None else check_positive(
            "length_scale", length_scale)
        self.thruster_names = None if thruster_names is None else list(thruster_names)
        self.events: list[SwitchEvent] = []
        self.current: LawDecision | None = None
        self._flags = {"force_spread": False, "rank3_spread": False, "turn_spread": False,
                       "lateral_ratio": False}

    def reset(self) -> None:
        """Forget the history (events, flags, forward axis)."""
        self.events.clear()
        self.current = None
        self._flags = dict.fromkeys(self._flags, False)

    def _scale_from(self, A: NDArray[np.float64]) -> float:
        force = np.hypot(A[0], A[1])
        working = force > 1e-12 * max(float(force.max()), 1e-300)
        if not working.any():
            return 1.0
        arms = np.abs(A[2, working]) / force[working]
        largest = float(arms.max())
        return largest if largest > 0.0 else 1.0

    def select(self, t: float, A: ArrayLike, lower: ArrayLike | None = None,
               upper: ArrayLike | None = None, demand: float | None = None,
               names: Sequence[str] | None = None) -> LawDecision:
        """Decide for time ``t`` [s] and actuation ``A`` (3 x n, efficiencies included).

        Parameters
        ----------
        t
            Time [s].
        A
            Actuation matrix (3 x n).
        lower, upper
            (n,) thrust bounds [N], optional: they pick the sign of the forward axis and, with
            ``demand``, enable the capability check.
        demand
            Horizontal force [N] the path needs (optional, >= 0).
        names
            Thruster names for the reasons (default: the selector's, else T1..Tn).
        """
        time = as_finite_float("t", t)
        matrix = as_finite_array("A", A, (3, None))
        low = high = None
        need = None
        if lower is not None and upper is not None:
            n = matrix.shape[1]
            low = as_finite_array("lower", lower, (n,), allow_inf=True)
            high = as_finite_array("upper", upper, (n,), allow_inf=True)
            if demand is not None:
                need = as_finite_float("demand", demand)
                if need < 0:
                    raise ValidationError("demand", "a force >= 0 [N]", demand)
        # the caller may change its A later: the reason, built when read, keeps a copy
        return self._select_checked(time, matrix, low, high, need, names, matrix.copy())

    def _select_checked(self, time: float, matrix: NDArray[np.float64],
                        low: NDArray[np.float64] | None, high: NDArray[np.float64] | None,
                        need: float | None, names: Sequence[str] | None,
                        kept: NDArray[np.float64]) -> LawDecision:
        """:meth:`select` of checked values (what :class:`PathFollower` calls per step).

        ``time`` a finite float, ``matrix`` a finite float array (3, n), ``low`` and ``high``
        (n,) float arrays without NaN (both or neither), ``need`` a finite float >= 0 or None
        (None also without bounds). ``kept``: ``matrix`` or a copy of it that nobody changes
        afterwards (the reason, built when first read, uses it).
        """
        if self.length_scale is None:
            self.length_scale = self._scale_from(matrix)
        measures, left = _measures_and_left(matrix, self.length_scale)
        force_spread = measures["force_spread"]
        turn_spread = measures["turn_spread"]
        flags = self._flags
        first = self.current is None
        on, off = self.on_threshold, self.off_threshold
        # the hysteresis of _flag, written out
        spread = flags["force_spread"] = force_spread > (
            off if flags["force_spread"] and not first else on)
        rank3 = flags["rank3_spread"] = measures["rank3_spread"] > (
            off if flags["rank3_spread"] and not first else on)
        turn = flags["turn_spread"] = turn_spread > (
            off if flags["turn_spread"] and not first else on)
        capable = False
        lateral = None
        if need is not None:
            capability = _lateral_capability(matrix, low, high)
            ratio = math.inf if need == 0.0 and capability > 0.0 else (
                capability / need if need > 0.0 else 0.0)
            measures["lateral_capability"] = capability
            measures["lateral_ratio"] = ratio
            measures["demand"] = need
            lateral = (capability, need)
            capable = flags["lateral_ratio"] = ratio > (
                self.capability_off if flags["lateral_ratio"] and not first
                else self.capability_on)
        source = names if names is not None else self.thruster_names
        label_source = None if source is None else tuple(source)
        previous = self.current
        if spread or (force_spread > RANK_FLOOR and (capable or not turn)):
            law, alpha, orientation = "C", None, rank3
            case = "C-spread" if spread else ("C-capable" if capable else "C-weak")
        elif turn or turn_spread > RANK_FLOOR:
            law, orientation, case = "C'", False, "C'"
            previous_axis = previous.forward_axis if previous is not None else None
            alpha = _forward_axis(matrix, low, high, previous_axis, left)
        else:
            law, orientation, alpha = "none", False, None
            case = "none-no-force" if not np.count_nonzero(matrix[:2]) else "none-one-line"
        decision = LawDecision._explained_later(
            law, orientation, alpha, measures, _explain,
            (case, orientation, alpha, force_spread, measures["rank3_spread"], turn_spread,
             lateral, kept, label_source))
        mode = "C+orientation" if law == "C" and orientation else law
        if previous is None or previous.mode != mode:
            self.events.append(SwitchEvent(time, None if previous is None else previous.mode,
                                           mode, decision.reason))
        self.current = decision
        return decision


def _explain(case: str, orientation: bool, alpha: float | None, force_spread: float,
             rank3_spread: float, turn_spread: float, lateral: tuple[float, float] | None,
             matrix: NDArray[np.float64], names: Sequence[str] | None) -> str:
    """The reason of a :meth:`LawSelector.select` decision, in words.

    ``case``: which branch decided (``"C-spread"``, ``"C-capable"``, ``"C-weak"``, ``"C'"``,
    ``"none-no-force"``, ``"none-one-line"``); ``lateral``: (lateral capability [N], demand
    [N]) when the capability was checked.
    """
    label = _names(matrix.shape[1], names)
    status = _thruster_status(matrix, label)
    prefix = f"{status}: " if status else ""
    spread_text = f"force spread {force_spread:.3g}"
    if case.startswith("C-"):
        if case == "C-spread":
            how = f"the thrusters push in directions far enough apart ({spread_text})"
        elif case == "C-capable":
            how = (f"the thrusters push in directions close together ({spread_text}), but "
                   f"they can still push {lateral[0]:.3g} N in their "
                   f"weakest direction where {lateral[1]:.3g} N is needed")
        else:
            how = (f"the thrusters push in directions close together ({spread_text}) and "
                   f"nothing else can steer: the path is followed as far as the weak "
                   f"thrusters allow")
        if orientation:
            return (f"{prefix}{how}, and forces and moment are independent (rank-3 "
                    f"spread {rank3_spread:.3g}): law C steers the path "
                    f"through the sideslip, with the orientation task")
        return (f"{prefix}{how}, but force and moment are tied (rank 2, rank-3 "
                f"spread {rank3_spread:.3g}): law C steers the path through "
                f"the sideslip, no orientation task")
    if case == "C'":
        reason = (f"{prefix}the remaining thrusters push along one direction "
                  f"({math.degrees(alpha):.1f} deg in the body, {spread_text}) but not on "
                  f"one line (turn spread {turn_spread:.3g}): they can push "
                  f"along that axis and turn, so the path is steered through the heading")
        if lateral is not None:
            reason += (f"; sideways they manage {max(lateral[0], 0):.3g}"
                       f" N where {lateral[1]:.3g} N is needed")
        return reason
    if case == "none-no-force":
        what = "no thruster can push any more"
    else:
        what = ("the remaining thrusters push along one line (turn spread "
                f"{turn_spread:.3g}): every push comes with the same "
                "moment, so neither course nor heading can be steered")
    return f"{prefix}{what}; the path cannot be followed"
