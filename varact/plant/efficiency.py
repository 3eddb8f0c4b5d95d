"""Efficiency schedules d_i(t, state) in [0, 1]: 1 = nominal thruster, 0 = lost.

A schedule is a callable ``(t, state) -> float`` with an ``events()`` method listing the times
at which something changes (used by the closed loop to mark faults and align control steps).
:class:`VehicleEfficiency` combines one schedule per thruster into the vector d(t, state).
"""

from __future__ import annotations

import bisect
import math
from abc import ABC, abstractmethod
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from varact._validation import as_finite_float, check_in_interval, check_positive
from varact.errors import Described, ValidationError

__all__ = [
    "CallableEfficiency",
    "ConstantEfficiency",
    "EfficiencyEvent",
    "EfficiencySchedule",
    "SPEED_MEASURES",
    "RampEfficiency",
    "SequenceEfficiency",
    "SpeedDependentEfficiency",
    "StepEfficiency",
    "VehicleEfficiency",
    "start_time",
]


@dataclass(frozen=True)
class EfficiencyEvent:
    """A time at which a thruster's efficiency changes.

    Attributes
    ----------
    time
        When it happens [s].
    thruster
        Index of the thruster (``-1`` when not yet attached to a vehicle).
    kind
        ``"step"``, ``"ramp-start"``, ``"ramp-end"`` or ``"custom"``.
    description
        Human-readable text, e.g. ``"T1: d 1 -> 0"``.
    value
        The efficiency after the event, when known.
    """

    time: float
    thruster: int
    kind: str
    description: str
    value: float | None = None


def _unit_interval(name: str, value: object) -> float:
    return check_in_interval(name, value, 0.0, 1.0)


class EfficiencySchedule(ABC):
    """Base class of one thruster's efficiency schedule."""

    @abstractmethod
    def __call__(self, t: float, state: NDArray[np.float64] | None = None) -> float:
        """Return the efficiency in [0, 1] at time ``t`` [s] and vehicle ``state``."""

    def events(self) -> list[EfficiencyEvent]:
        """Return the times at which the schedule changes (empty for a smooth one)."""
        return []

    @property
    def depends_on_state(self) -> bool:
        """Whether the value depends on the vehicle state (not only on time)."""
        return False

    def steady_interval(self, t: float) -> tuple[float, float] | None:
        """An interval ``[start, end)`` [s] holding ``t`` on which the value does not change.

        On it the value is the same at every time and for every state, so a caller may
        evaluate the schedule once and reuse the value (the closed loop does, at every
        Runge-Kutta stage). ``None`` (the default) when there is no such interval around
        ``t``: inside a ramp, or for a schedule that reads the state or a user function.
        """
        return None


@dataclass(frozen=True)
class ConstantEfficiency(EfficiencySchedule):
    """A constant efficiency ``value`` in [0, 1]."""

    value: float = 1.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "value", _unit_interval("value", self.value))

    def __call__(self, t: float, state: NDArray[np.float64] | None = None) -> float:
        """Return the constant value."""
        return self.value

    def steady_interval(self, t: float) -> tuple[float, float] | None:
        """All times."""
        return (-math.inf, math.inf)


@dataclass(frozen=True)
class StepEfficiency(EfficiencySchedule):
    """Efficiency ``before`` until ``time`` [s], then ``value`` (a sudden fault or recovery).

    The new value applies from ``t >= time`` on.
    """

    time: float
    value: float
    before: float = 1.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "time", as_finite_float("time", self.time))
        object.__setattr__(self, "value", _unit_interval("value", self.value))
        object.__setattr__(self, "before", _unit_interval("before", self.before))

    def __call__(self, t: float, state: NDArray[np.float64] | None = None) -> float:
        """Return ``before`` or ``value``."""
        return self.value if t >= self.time else self.before

    def steady_interval(self, t: float) -> tuple[float, float] | None:
        """Before the step, or from the step on."""
        return (self.time, math.inf) if t >= self.time else (-math.inf, self.time)

    def events(self) -> list[EfficiencyEvent]:
        """The one step."""
        text = f"d {self.before:g} -> {self.value:g}"
        return [EfficiencyEvent(self.time, -1, "step", text, self.value)]


@dataclass(frozen=True)
class RampEfficiency(EfficiencySchedule):
    """Linear ramp from ``v0`` at ``t0`` to ``v1`` at ``t1`` [s], constant outside."""

    t0: float
    t1: float
    v0: float = 1.0
    v1: float = 0.0

    def __post_init__(self) -> None:
        t0 = as_finite_float("t0", self.t0)
        t1 = as_finite_float("t1", self.t1)
        if not t1 > t0:
            raise ValidationError("t1", f"a time > t0 = {t0:g}", self.t1)
        object.__setattr__(self, "t0", t0)
        object.__setattr__(self, "t1", t1)
        object.__setattr__(self, "v0", _unit_interval("v0", self.v0))
        object.__setattr__(self, "v1", _unit_interval("v1", self.v1))

    def __call__(self, t: float, state: NDArray[np.float64] | None = None) -> float:
        """Return the ramp's value at ``t``."""
        if t <= self.t0:
            return self.v0
        if t >= self.t1:
            return self.v1
        fraction = (t - self.t0) / (self.t1 - self.t0)
        return self.v0 + fraction * (self.v1 - self.v0)

    def steady_interval(self, t: float) -> tuple[float, float] | None:
        """Before the ramp, or from its end on; ``None`` while it ramps (and at ``t0``)."""
        if t < self.t0:
            return (-math.inf, self.t0)
        if t >= self.t1:
            return (self.t1, math.inf)
        return None

    def events(self) -> list[EfficiencyEvent]:
        """Start and end of the ramp."""
        return [
            EfficiencyEvent(self.t0, -1, "ramp-start", f"d ramps {self.v0:g} -> {self.v1:g}",
                            self.v0),
            EfficiencyEvent(self.t1, -1, "ramp-end", f"d reaches {self.v1:g}", self.v1),
        ]


#: what a :class:`SpeedDependentEfficiency` reads: the surge speed |u|, or the speed over
#: ground sqrt(u^2 + v^2) (the plant has no current, so it is also the speed through water)
SPEED_MEASURES = ("surge", "ground")


@dataclass(frozen=True)
class SpeedDependentEfficiency(EfficiencySchedule):
    """Efficiency falling with speed: ``d = clip(1 - speed / critical_speed, minimum, 1)``.

    The usual model of a tunnel (cross-flow) thruster that loses effect at speed.

    Parameters
    ----------
    critical_speed
        Speed U_c [m/s] at which the thruster would be useless, ``> 0``.
    minimum
        Floor of the efficiency, in [0, 1].
    measure
        The speed it reads: ``"surge"`` (default), the surge speed ``|u|``, or ``"ground"``,
        the speed over ground ``sqrt(u^2 + v^2)`` (they differ when the vehicle crabs).
    """

    critical_speed: float
    minimum: float = 0.0
    measure: str = "surge"

    def __post_init__(self) -> None:
        object.__setattr__(
            self, "critical_speed", check_positive("critical_speed", self.critical_speed)
        )
        object.__setattr__(self, "minimum", _unit_interval("minimum", self.minimum))
        if self.measure not in SPEED_MEASURES:
            raise ValidationError("measure", "one of " + ", ".join(map(repr, SPEED_MEASURES)),
                                  self.measure)

    def speed(self, state: NDArray[np.float64]) -> float:
        """The speed this schedule reads from ``state`` [m/s]."""
        if self.measure == "surge":
            return abs(float(state[3]))
        return math.hypot(float(state[3]), float(state[4]))

    def __call__(self, t: float, state: NDArray[np.float64] | None = None) -> float:
        """Return the efficiency at the speed of ``state`` (surge ``state[3]``, or over ground)."""
        if state is None:
            raise ValidationError("state", "the vehicle state [x, y, theta_m, u, v, r]", None,
                                  "A speed-dependent efficiency needs the state.")
        value = 1.0 - self.speed(state) / self.critical_speed
        return min(1.0, max(self.minimum, value))

    @property
    def depends_on_state(self) -> bool:
        """True: it reads the speed."""
        return True


def start_time(schedule: EfficiencySchedule) -> float:
    """When a schedule starts to differ from its initial value [s].

    A step's time, a ramp's start; ``-inf`` for schedules without a start (constant,
    speed-dependent, custom).
    """
    if isinstance(schedule, StepEfficiency):
        return schedule.time
    if isinstance(schedule, RampEfficiency):
        return schedule.t0
    return -math.inf


class SequenceEfficiency(EfficiencySchedule):
    """Several schedules of one thruster in turn, e.g. lost at 10 s, then back at 25 s.

    At time ``t`` the schedule in effect is the last one whose start (:func:`start_time`) is
    ``<= t``; before the first start, the first schedule (its ``before`` / ``v0`` value).

    Parameters
    ----------
    schedules
        Two or more schedules with strictly increasing starts; only the first may have no
        start (a constant or speed-dependent schedule in effect from the beginning).
    """

    def __init__(self, schedules: Sequence[EfficiencySchedule]):
        schedules = list(schedules)
        if len(schedules) < 1:
            raise ValidationError("schedules", "at least one schedule", "none")
        starts = []
        for i, schedule in enumerate(schedules):
            if not isinstance(schedule, EfficiencySchedule):
                raise ValidationError(f"schedules[{i}]", "an EfficiencySchedule", schedule)
            start = start_time(schedule)
            if i > 0 and not start > starts[-1]:
                previous = f"{starts[-1]:g} s" if math.isfinite(starts[-1]) else "the start"
                raise ValidationError(
                    f"schedules[{i}]", f"a step or ramp starting after the previous schedule "
                    f"({previous})", Described(f"a start at {start:g} s"),
                    "List a thruster's schedules in time order; only the first may be a "
                    "constant or speed-dependent one.")
            starts.append(start)
        self.schedules = tuple(schedules)
        self.starts = tuple(starts)

    def active(self, t: float) -> EfficiencySchedule:
        """The schedule in effect at ``t``."""
        index = max(0, bisect.bisect_right(self.starts, t) - 1)
        return self.schedules[index]

    def __call__(self, t: float, state: NDArray[np.float64] | None = None) -> float:
        """Return the value of the schedule in effect at ``t``."""
        return self.active(t)(t, state)

    def steady_interval(self, t: float) -> tuple[float, float] | None:
        """That of the schedule in effect, within the time it is in effect."""
        index = max(0, bisect.bisect_right(self.starts, t) - 1)
        inner = self.schedules[index].steady_interval(t)
        if inner is None:
            return None
        start = self.starts[index] if index > 0 else -math.inf
        end = self.starts[index + 1] if index + 1 < len(self.starts) else math.inf
        return (max(start, inner[0]), min(end, inner[1]))

    def events(self) -> list[EfficiencyEvent]:
        """Each schedule's events while it is in effect."""
        found = []
        ends = (*self.starts[1:], math.inf)
        for k, (schedule, end) in enumerate(zip(self.schedules, ends, strict=True)):
            begin = -math.inf if k == 0 else self.starts[k]
            found += [event for event in schedule.events() if begin <= event.time < end]
        return found

    @property
    def depends_on_state(self) -> bool:
        """Whether any of the schedules reads the state."""
        return any(s.depends_on_state for s in self.schedules)

    def __repr__(self) -> str:
        return f"SequenceEfficiency({list(self.schedules)!r})"


class CallableEfficiency(EfficiencySchedule):
    """A user function ``d(t, state)``; its result is checked to be in [0, 1] at every call.

    Parameters
    ----------
    function
        ``function(t, state) -> float``.
    events
        Optional times [s] (or :class:`EfficiencyEvent` objects) at which it changes abruptly.
    depends_on_state
        Whether it reads the state.
    """

    def __init__(
        self,
        function: Callable[[float, NDArray[np.float64] | None], float],
        events: Iterable[float | EfficiencyEvent] = (),
        depends_on_state: bool = True,
    ):
        if not callable(function):
            raise ValidationError("function", "a callable d(t, state)", function)
        self.function = function
        self._events = [
            event if isinstance(event, EfficiencyEvent)
            else EfficiencyEvent(as_finite_float("events[]", event), -1, "custom",
                                 "user-defined change")
            for event in events
        ]
        self._depends_on_state = bool(depends_on_state)

    def __call__(self, t: float, state: NDArray[np.float64] | None = None) -> float:
        """Return the user function's value, checked."""
        value = self.function(t, state)
        try:
            number = float(value)
        except (TypeError, ValueError):
            raise ValidationError("efficiency function result", "a number in [0, 1]",
                                  value) from None
        if not (0.0 <= number <= 1.0) or math.isnan(number):
            raise ValidationError(f"efficiency function result at t = {t:g}",
                                  "a number in [0, 1]", value,
                                  "Clip inside your function if that is what you mean.")
        return number

    def events(self) -> list[EfficiencyEvent]:
        """The user-declared events."""
        return list(self._events)

    @property
    def depends_on_state(self) -> bool:
        """As declared by the user."""
        return self._depends_on_state


def _own_steady_interval(schedule: EfficiencySchedule) -> bool:
    """Whether the class that defines ``__call__`` also defines ``steady_interval``.

    A subclass that changes the value (its own ``__call__``) but inherits its parent's
    intervals might not be steady on them: it is evaluated at every call instead.
    """
    for cls in type(schedule).__mro__:
        if "__call__" in cls.__dict__:
            return "steady_interval" in cls.__dict__ and cls is not EfficiencySchedule
    return False


ScheduleLike = EfficiencySchedule | float | Callable[[float, NDArray[np.float64] | None], float]


def _as_schedule(name: str, schedule: ScheduleLike) -> EfficiencySchedule:
    if isinstance(schedule, EfficiencySchedule):
        return schedule
    if isinstance(schedule, (int, float, np.floating)) and not isinstance(schedule, bool):
        return ConstantEfficiency(_unit_interval(name, schedule))
    if callable(schedule):
        return CallableEfficiency(schedule)
    raise ValidationError(name, "an EfficiencySchedule, a number in [0, 1] or a callable",
                          schedule)


class VehicleEfficiency:
    """Efficiencies of all n thrusters of a vehicle, ``d(t, state)`` of shape (n,).

    Parameters
    ----------
    n
        Number of thrusters.
    schedules
        Per-thruster schedules: a mapping ``{index: schedule}`` (others stay at 1) or a
        sequence of n schedules. A schedule may be an :class:`EfficiencySchedule`, a number
        in [0, 1] or a callable ``d(t, state)``.

    Examples
    --------
    >>> eff = VehicleEfficiency(3, {0: StepEfficiency(time=20.0, value=0.0)})
    >>> eff(25.0, None).tolist()
    [0.0, 1.0, 1.0]
    """

    def __init__(
        self,
        n: int,
        schedules: Mapping[int, ScheduleLike] | Sequence[ScheduleLike] | None = None,
    ):
        if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1:
            raise ValidationError("n", "a positive integer (number of thrusters)", n)
        self.n = int(n)
        per_thruster: list[EfficiencySchedule] = [ConstantEfficiency(1.0)] * self.n
        if schedules is None:
            pass
        elif isinstance(schedules, Mapping):
            for key, schedule in schedules.items():
                if isinstance(key, bool) or not isinstance(key, (int, np.integer)) \
                        or not 0 <= key < self.n:
                    raise ValidationError("schedules key", f"a thruster index in [0, {self.n})",
                                          key)
                per_thruster[int(key)] = _as_schedule(f"schedules[{key}]", schedule)
        else:
            schedules = list(schedules)
            if len(schedules) != self.n:
                raise ValidationError("schedules", f"{self.n} schedules (one per thruster)",
                                      f"{len(schedules)} schedules")
            per_thruster = [_as_schedule(f"schedules[{i}]", s) for i, s in enumerate(schedules)]
        self.schedules: tuple[EfficiencySchedule, ...] = tuple(per_thruster)
        self.depends_on_state = any(s.depends_on_state for s in self.schedules)
        # schedules without steady intervals of their own are evaluated at every call
        self._can_be_steady = all(_own_steady_interval(s) for s in self.schedules)
        # (start, end, value): d on [start, end), replaced as one tuple (threads read it)
        self._steady: tuple[float, float, NDArray[np.float64] | None] = (0.0, 0.0, None)

    def __getstate__(self) -> dict:
        state = self.__dict__.copy()
        state["_steady"] = (0.0, 0.0, None)  # a cache: rebuilt at the first call
        return state

    @classmethod
    def nominal(cls, n: int) -> VehicleEfficiency:
        """All thrusters at efficiency 1 for ever."""
        return cls(n)

    def __call__(self, t: float, state: ArrayLike | None = None) -> NDArray[np.float64]:
        """Return d(t, state), shape (n,) (a new array)."""
        return self.shared_value(t, state).copy()

    def steady_value(self, t: float) -> NDArray[np.float64] | None:
        """Return what :meth:`shared_value` returns at ``t`` if no schedule need be evaluated.

        That is when ``t`` lies in the steady interval of the last evaluation; else ``None``.
        """
        start, end, value = self._steady
        return value if start <= t < end else None

    def shared_value(self, t: float, state: ArrayLike | None = None) -> NDArray[np.float64]:
        """Return d(t, state) (n,) as a read-only array that later calls may return again.

        Equal to :meth:`__call__`. While every schedule is steady
        (:meth:`EfficiencySchedule.steady_interval`), the value is evaluated once per
        interval and the same array comes back for every time in it: the closed loop calls
        this at each Runge-Kutta stage.
        """
        start, end, value = self._steady
        if start <= t < end:
            return value  # type: ignore[return-value]
        value = np.array([schedule(t, state) for schedule in self.schedules])
        value.setflags(write=False)
        if self._can_be_steady:
            intervals = [schedule.steady_interval(t) for schedule in self.schedules]
            if None not in intervals:
                self._steady = (max(i[0] for i in intervals),  # type: ignore[index]
                                min(i[1] for i in intervals), value)  # type: ignore[index]
        return value

    def events(self, names: Sequence[str] | None = None) -> list[EfficiencyEvent]:
        """All events of all thrusters, sorted by time, with thruster indices filled in.

        The description starts with the thruster's name: ``names[i]`` when given (a
        vehicle's ``thruster_names``), else ``T1`` ... ``Tn``.
        """
        found = []
        for index, schedule in enumerate(self.schedules):
            name = names[index] if names is not None and index < len(names) \
                else f"T{index + 1}"
            for event in schedule.events():
                found.append(EfficiencyEvent(event.time, index, event.kind,
                                             f"{name}: {event.description}", event.value))
        return sorted(found, key=lambda event: (event.time, event.thruster))

    def with_schedule(self, index: int, schedule: ScheduleLike) -> VehicleEfficiency:
        """Return a copy in which thruster ``index`` follows ``schedule``."""
        mapping = dict(enumerate(self.schedules))
        mapping[index] = schedule
        return VehicleEfficiency(self.n, mapping)

    def __repr__(self) -> str:
        return f"VehicleEfficiency(n={self.n}, schedules={list(self.schedules)!r})"
