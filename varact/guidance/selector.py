"""Choosing law C or C' from the current actuation matrix (report conditions 13 and 24).

The selector looks only at ``A = A' diag(d)`` (3 x n, efficiencies included):

- condition 13, two working non-colinear thrusters: ``max_{i<j} |det(c_i, c_j)|`` over the
  force parts ``c_i = A[:2, i]`` (``= d_i d_j |sin(a_j - a_i)|`` for unit columns) -> law C;
- rank 3 (an orientation task is achievable too): ``max |det|`` over triples of columns of
  ``A`` with its torque row divided by a length scale;
- condition 24, colinear thrusters not on one line: with ``e`` the common force direction
  (the forward axis), ``max_{i<j}`` of the 2 x 2 minors of ``[e^T A[:2]; A[2] / L]`` -> law C'.
- otherwise (rank <= 1): the path cannot be followed.

Each measure is compared with an ``on`` threshold to become true and a lower ``off``
threshold to become false again (hysteresis), so an efficiency that drifts or jitters around
a threshold cannot make the law chatter. Every change is recorded as a :class:`SwitchEvent`.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from varact._validation import as_finite_array, as_finite_float, check_positive
from varact.errors import ValidationError
from varact.guidance.frenet import wrap_angle

__all__ = ["LawDecision", "LawSelector", "SwitchEvent", "actuation_measures", "forward_axis"]

#: mode labels used in decisions and events
MODES = ("C+orientation", "C", "C'", "none")


@dataclass(frozen=True, slots=True)
class SwitchEvent:
    """A change of guidance law.

    Attributes
    ----------
    time
        [s].
    previous
        Mode before (``None`` for the first selection): ``"C+orientation"``, ``"C"``,
        ``"C'"`` or ``"none"``.
    new
        Mode after.
    reason
        Why, in words, with the measures that triggered it.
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
        ``"C"``, ``"C'"`` or ``"none"``.
    orientation
        Whether an orientation task is achievable (law C with rank-3 actuation).
    forward_axis
        Body angle of the forward axis [rad] for law C' (None otherwise).
    measures
        ``non_colinear`` (condition 13), ``rank3`` and ``colinear_turn`` (condition 24).
    reason
        Explanation, in words.
    """

    law: str
    orientation: bool
    forward_axis: float | None
    measures: dict[str, float] = field(default_factory=dict)
    reason: str = ""

    @property
    def mode(self) -> str:
        """``"C+orientation"``, ``"C"``, ``"C'"`` or ``"none"``."""
        if self.law == "C" and self.orientation:
            return "C+orientation"
        return self.law

    @property
    def can_follow(self) -> bool:
        """False when the actuation has rank <= 1: the path cannot be followed."""
        return self.law != "none"


def _pair_minors(top: NDArray[np.float64], bottom: NDArray[np.float64]) -> float:
    """Largest |top_i bottom_j - bottom_i top_j| over pairs of columns."""
    minors = top[:, None] * bottom[None, :] - bottom[:, None] * top[None, :]
    return float(np.abs(minors).max()) if minors.size else 0.0


_TRIPLES: dict[int, NDArray[np.intp]] = {}


def _triple_determinant(A: NDArray[np.float64]) -> float:
    """Largest |det| of three columns of A (0 with fewer than three columns)."""
    n = A.shape[1]
    if n < 3:
        return 0.0
    triples = _TRIPLES.get(n)
    if triples is None:
        triples = np.array(list(itertools.combinations(range(n), 3)), dtype=np.intp)
        _TRIPLES[n] = triples
    blocks = np.transpose(A[:, triples], (1, 0, 2))  # (count, 3, 3)
    return float(np.abs(np.linalg.det(blocks)).max())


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
    forces = matrix[:2]
    left, _, _ = np.linalg.svd(forces, full_matrices=False)
    e = left[:, 0]
    push = e @ forces
    if lower is not None and upper is not None:
        low = as_finite_array("lower", lower, (matrix.shape[1],), allow_inf=True)
        high = as_finite_array("upper", upper, (matrix.shape[1],), allow_inf=True)
        ahead = float(np.maximum(high * push, low * push).sum())
        astern = float(np.maximum(-high * push, -low * push).sum())
        preference = ahead - astern
        scale = abs(ahead) + abs(astern)
    else:
        preference = float(push.sum())
        scale = float(np.abs(push).sum())
    if abs(preference) <= 1e-9 * max(scale, 1e-300):
        if previous is not None:
            preference = math.cos(previous) * e[0] + math.sin(previous) * e[1]
        else:
            preference = e[0] if abs(e[0]) > 1e-12 else e[1]
    if preference < 0:
        e = -e
    return wrap_angle(math.atan2(e[1], e[0]))


def actuation_measures(A: ArrayLike, length_scale: float = 1.0) -> dict[str, float]:
    """Return the three measures used by the selector for ``A`` (3 x n).

    ``non_colinear`` (condition 13), ``rank3`` and ``colinear_turn`` (condition 24, for the
    principal force direction), dimensionless with the torque row divided by ``length_scale``.
    """
    matrix = as_finite_array("A", A, (3, None))
    scale = check_positive("length_scale", length_scale)
    scaled = matrix.copy()
    scaled[2] /= scale
    non_colinear = _pair_minors(matrix[0], matrix[1])
    rank3 = _triple_determinant(scaled)
    if np.abs(matrix[:2]).max() > 0.0:
        alpha = forward_axis(matrix)
        along = math.cos(alpha) * matrix[0] + math.sin(alpha) * matrix[1]
        colinear_turn = _pair_minors(along, scaled[2])
    else:
        colinear_turn = 0.0
    return {"non_colinear": non_colinear, "rank3": rank3, "colinear_turn": colinear_turn}


class LawSelector:
    """Pick law C, C' or none from the actuation matrix, with hysteresis.

    Parameters
    ----------
    on_threshold
        A measure must exceed this to switch a condition on (default 0.1: e.g. two
        perpendicular unit thrusters at efficiencies 0.32 each, or one of them at 0.1).
    off_threshold
        ... and fall below this to switch it off again (default 0.05); must be
        < ``on_threshold``.
    length_scale
        [m] dividing the torque row; default: the largest torque arm of the first matrix seen
        (so the measures are dimensionless and independent of the efficiencies).

    Attributes
    ----------
    events : list[SwitchEvent]
        Every change, including the first selection (``previous = None``).
    current : LawDecision | None
        The last decision.
    """

    def __init__(self, on_threshold: float = 0.1, off_threshold: float = 0.05,
                 length_scale: float | None = None):
        self.on_threshold = check_positive("on_threshold", on_threshold)
        self.off_threshold = check_positive("off_threshold", off_threshold)
        if self.off_threshold >= self.on_threshold:
            raise ValidationError("off_threshold", f"a value < on_threshold = {on_threshold:g}",
                                  off_threshold, "Hysteresis needs off < on.")
        self.length_scale = None if length_scale is None else check_positive(
            "length_scale", length_scale)
        self.events: list[SwitchEvent] = []
        self.current: LawDecision | None = None
        self._flags = {"non_colinear": False, "rank3": False, "colinear_turn": False}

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
               upper: ArrayLike | None = None) -> LawDecision:
        """Decide for time ``t`` [s] and actuation ``A`` (3 x n, efficiencies included).

        ``lower``/``upper`` (n,) thrust bounds [N], optional, pick the sign of the forward
        axis (the direction in which the vehicle can push harder).
        """
        time = as_finite_float("t", t)
        matrix = as_finite_array("A", A, (3, None))
        if self.length_scale is None:
            self.length_scale = self._scale_from(matrix)
        measures = actuation_measures(matrix, self.length_scale)
        first = self.current is None
        for key, value in measures.items():
            threshold = self.off_threshold if (self._flags[key] and not first) else \
                self.on_threshold
            self._flags[key] = value > threshold
        previous = self.current
        if self._flags["non_colinear"]:
            law, orientation, alpha = "C", self._flags["rank3"], None
            if orientation:
                reason = (f"rank 3: two non-colinear thrusters (condition 13, "
                          f"{measures['non_colinear']:.3g}) and an independent torque "
                          f"({measures['rank3']:.3g}): path and orientation")
            else:
                reason = (f"condition 13 holds ({measures['non_colinear']:.3g}) but the "
                          f"actuation has rank 2 ({measures['rank3']:.3g} below threshold): "
                          f"path only, no orientation task")
        elif self._flags["colinear_turn"]:
            law, orientation = "C'", False
            previous_axis = previous.forward_axis if previous is not None else None
            alpha = forward_axis(matrix, lower, upper, previous_axis)
            reason = (f"working thrusters colinear (condition 13: "
                      f"{measures['non_colinear']:.3g}) and not on one line (condition 24: "
                      f"{measures['colinear_turn']:.3g}): go forward along "
                      f"{math.degrees(alpha):.1f} deg and turn")
        else:
            law, orientation, alpha = "none", False, None
            reason = (f"actuation rank <= 1 (condition 13: {measures['non_colinear']:.3g}, "
                      f"condition 24: {measures['colinear_turn']:.3g}): the path cannot be "
                      f"followed")
        decision = LawDecision(law, orientation, alpha, measures, reason)
        if previous is None or previous.mode != decision.mode:
            self.events.append(SwitchEvent(time, None if previous is None else previous.mode,
                                           decision.mode, reason))
        self.current = decision
        return decision
