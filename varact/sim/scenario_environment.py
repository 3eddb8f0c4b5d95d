"""The ``[environment]`` table of a scenario: current, disturbance, state noise, feed-forward.

What the controller knows of the current is ``feedforward``.

Keys (all optional; ``examples/schema.toml`` documents them with an example)::

    [environment]
    feedforward = "none"     # "none": the controller's model is still water; "known": it is
                             # KnownCurrentModel(dynamics, current); "estimate": a current
                             # observer (varact.control.current_observer) estimates it
    [environment.current]    # type = "constant": speed + direction, or velocity = [Vx, Vy];
                             # type = "expression": vx, vy numpy expressions of t, x, y
    [environment.disturbance]  # type = "sinusoids" (amplitudes, frequencies, phases) or
                               # "band-limited" (std, cutoff, seed, components); frame
    [environment.state_noise]  # std (6 numbers), seed
    [environment.estimator]    # keyword options of the current observer ("estimate" only)

Every error names its key path (e.g. ``environment.current.speed``).
"""

from __future__ import annotations

import inspect
import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from varact.errors import Described, ValidationError
from varact.guidance.paths._expression import compile_expression
from varact.plant import (
    CallableCurrent,
    ConstantCurrent,
    CurrentField,
    Disturbance,
    KnownCurrentModel,
    SinusoidalDisturbance,
    StateNoise,
    Vehicle,
)
from varact.plant.dynamics import Dynamics
from varact.sim.schema import MAX_MAGNITUDE, Table

__all__ = ["CURRENT_TYPES", "DISTURBANCE_TYPES", "FEEDFORWARD", "MAX_COMPONENTS",
           "Environment", "ExpressionVelocity", "build_environment"]

#: what the controller knows of the current (``environment.feedforward``)
FEEDFORWARD = ("none", "known", "estimate")
#: ``environment.current.type`` values
CURRENT_TYPES = ("constant", "expression")
#: ``environment.disturbance.type`` values
DISTURBANCE_TYPES = ("sinusoids", "band-limited")
#: most sinusoids of a disturbance (each costs a sine per axis per derivative evaluation)
MAX_COMPONENTS = 4096
#: variables of a current expression: time [s] and inertial position [m]
CURRENT_VARIABLES = ("t", "x", "y")


@dataclass
class Environment:
    """The environment of a scenario and the controller's knowledge of it.

    Attributes
    ----------
    current, disturbance, state_noise
        The plant's (each ``None`` when absent).
    feedforward
        ``"none"``, ``"known"`` or ``"estimate"``.
    estimator_options
        Keyword options of the current observer (``feedforward = "estimate"``).
    """

    current: CurrentField | None = None
    disturbance: Disturbance | None = None
    state_noise: StateNoise | None = None
    feedforward: str = "none"
    estimator_options: dict[str, Any] = field(default_factory=dict)

    @property
    def is_still(self) -> bool:
        """Whether there is nothing at all (the still-water run, bit for bit)."""
        return self.current is None and self.disturbance is None and self.state_noise is None

    def plant(self, vehicle: Vehicle) -> Vehicle:
        """``vehicle`` in this environment (``vehicle`` itself when there is nothing)."""
        if self.is_still:
            return vehicle
        return vehicle.with_environment(self.current, self.disturbance, self.state_noise)

    def controller_model(self, dynamics: Dynamics) -> Dynamics | None:
        """The controller's dynamics, when they differ from the plant's.

        ``None`` (the plant's own) for ``"none"`` and ``"estimate"``, a
        :class:`~varact.plant.KnownCurrentModel` for ``"known"``.
        """
        if self.feedforward == "known":
            assert self.current is not None  # checked when the table was read
            return KnownCurrentModel(dynamics, self.current)
        return None

    def controller_options(self) -> dict[str, Any]:
        """Further :class:`~varact.control.Controller` keywords of one run.

        A fresh current observer for ``"estimate"``, nothing otherwise.
        """
        if self.feedforward != "estimate":
            return {}
        return {"current_observer": current_observer_class()(**self.estimator_options)}


def current_observer_class() -> type:
    """The current estimator class, :class:`varact.control.CurrentObserver`."""
    from varact.control.current_observer import CurrentObserver

    return CurrentObserver


def _check_observer_options(observer: type, options: dict[str, Any], table: Table) -> None:
    """Build the observer once from ``options``; a bad option is an error at its key."""
    try:
        parameters = inspect.signature(observer).parameters.values()
    except (TypeError, ValueError):  # pragma: no cover - a class without a signature
        parameters = []
    known = {p.name for p in parameters if p.kind in (p.POSITIONAL_OR_KEYWORD, p.KEYWORD_ONLY)}
    if not parameters or any(p.kind is p.VAR_KEYWORD for p in parameters):
        known |= set(options)  # the constructor itself says which options it takes
    for key in options:
        if key not in known:
            table.error(key, "an option of the current observer: " + ", ".join(sorted(known)),
                        Described(f"unknown option {key!r}"))
    try:
        observer(**options)
    except ValidationError as error:
        name = error.name.split(".")[-1] if error.name else ""
        table.error(name if name in options else next(iter(options), "<options>"),
                    error.expected, error.found, error.hint)
    except TypeError as error:
        table.error(next(iter(options), "<options>"), "options of the current observer",
                    Described(str(error)))


def _rows(table: Table, key: str, width: int, default: Any = None) -> np.ndarray | None:
    """An array of ``[...]`` rows of ``width`` finite numbers (K x width)."""
    if not table.has(key):
        table.raw(key, None)
        return default
    rows = table.raw(key)
    what = f"an array of [{', '.join(['...'] * width)}] rows of {width} numbers"
    if not (isinstance(rows, list) and rows
            and all(isinstance(r, list) and len(r) == width for r in rows)):
        table.error(key, what, rows)
    for row in rows:
        for item in row:
            if isinstance(item, bool) or not isinstance(item, (int, float)) \
                    or not math.isfinite(item) or abs(item) > MAX_MAGNITUDE:
                table.error(key, f"{what}, finite, of magnitude <= {MAX_MAGNITUDE:g}", item)
    return np.array(rows, dtype=float)


class ExpressionVelocity:
    """``(t, x, y) -> (V_x, V_y)`` [m/s] from two safe numpy expressions of ``t, x, y``.

    Picklable (its compiled expressions pickle as their texts), so a run's vehicle can travel
    between processes.

    Parameters
    ----------
    vx, vy
        The expressions (see :func:`varact.guidance.paths._expression.compile_expression`).
    """

    def __init__(self, vx: str, vy: str):
        self.texts = (vx, vy)
        self._functions = tuple(compile_expression(key, text, CURRENT_VARIABLES)
                                for key, text in zip(("vx", "vy"), self.texts, strict=True))
        self.__name__ = f"({vx}, {vy})"

    def __call__(self, t: float, x: float, y: float) -> tuple[float, float]:
        """Return ``(V_x, V_y)`` [m/s] at time ``t`` [s] and position ``(x, y)`` [m]."""
        fx, fy = self._functions
        values = np.float64(t), np.float64(x), np.float64(y)
        with np.errstate(all="ignore"):  # a non-finite value is refused by CallableCurrent
            return float(fx(*values)), float(fy(*values))


def _expression_current(table: Table) -> CallableCurrent:
    texts = []
    for key in ("vx", "vy"):
        texts.append(table.string(key))
        with table.building():  # an error names environment.current.vx or .vy
            compile_expression(key, texts[-1], CURRENT_VARIABLES)
    current = CallableCurrent(ExpressionVelocity(*texts))
    try:  # evaluated once at the origin: a field that is not finite there is refused now
        current.velocity(0.0, np.zeros(2))
    except ValidationError:
        table.error("vx", "expressions that are finite at t = 0, x = y = 0",
                    f"({texts[0]}, {texts[1]})")
    return current


def _current(table: Table) -> CurrentField:
    kind = table.string("type", "constant", choices=CURRENT_TYPES)
    if kind == "expression":
        current: CurrentField = _expression_current(table)
    else:
        by_speed = table.has("speed") or table.has("direction")
        if by_speed and table.has("velocity"):
            table.error("velocity", "either velocity = [Vx, Vy] or speed + direction, not both",
                        Described("both"))
        if table.has("velocity"):
            current = ConstantCurrent(table.vector("velocity", 2))
        elif by_speed:
            current = ConstantCurrent.from_speed(table.number("speed", low=0.0),
                                                 table.number("direction"))
        else:
            table.error("speed", "speed [m/s] and direction [rad] (or velocity = [Vx, Vy])",
                        Described("nothing"))
    table.finish()
    return current


def _disturbance(table: Table) -> SinusoidalDisturbance:
    kind = table.string("type", choices=DISTURBANCE_TYPES)
    frame = table.string("frame", "body", choices=("body", "inertial"))
    if kind == "sinusoids":
        amplitudes = _rows(table, "amplitudes", 3)
        if amplitudes is None:
            table.error("amplitudes", "rows [X, Y, N] of amplitudes [N, N, N m], one per "
                        "frequency", Described("nothing"))
        k = amplitudes.shape[0]
        if k > MAX_COMPONENTS:
            table.error("amplitudes", f"at most {MAX_COMPONENTS} rows", Described(f"{k} rows"))
        frequencies = table.vector("frequencies")
        if len(frequencies) != k:
            table.error("frequencies", f"{k} frequencies [Hz] (one per amplitude row)",
                        Described(f"{len(frequencies)}"))
        if min(frequencies) < 0:
            table.error("frequencies", "frequencies >= 0 Hz", min(frequencies))
        phases = _rows(table, "phases", 3)
        if phases is not None and phases.shape[0] != k:
            table.error("phases", f"{k} rows [X, Y, N] of phases [rad]",
                        Described(f"{phases.shape[0]} rows"))
        disturbance = SinusoidalDisturbance(amplitudes, frequencies, phases, frame)
    else:
        std = table.vector("std", 3)
        if min(std) < 0:
            table.error("std", "standard deviations >= 0 [N, N, N m]", min(std))
        disturbance = SinusoidalDisturbance.band_limited(
            std, table.number("cutoff", low=0.0, low_open=True),
            table.integer("seed", low=0), table.integer("components", 64, low=1,
                                                        high=MAX_COMPONENTS), frame)
    table.finish()
    return disturbance


def _state_noise(table: Table) -> StateNoise:
    std = table.vector("std", 6)
    if min(std) < 0:
        table.error("std", "standard deviations >= 0 of [x, y, theta_m, u, v, r]", min(std))
    noise = StateNoise(std, table.integer("seed", low=0))
    table.finish()
    return noise


def build_environment(table: Table, dynamics: Dynamics) -> Environment:
    """Read an ``[environment]`` table for a vehicle with ``dynamics``.

    Raises
    ------
    ScenarioError
        Naming the key path of the first bad value.
    """
    feedforward = table.string("feedforward", "none", choices=FEEDFORWARD)
    current = _current(table.table("current")) if table.has("current") else None
    if current is not None and not dynamics.supports_current:
        table.error("current", "a vehicle whose dynamics separate rigid-body and fluid terms",
                    repr(dynamics), "Use a lapierre_auv, fossen3dof or supply_vessel model.")
    disturbance = _disturbance(table.table("disturbance")) if table.has("disturbance") \
        else None
    noise = _state_noise(table.table("state_noise")) if table.has("state_noise") else None
    options: dict[str, Any] = {}
    if table.has("estimator"):
        estimator = table.table("estimator")
        options = {key: estimator.raw(key) for key in list(estimator.data)}
        estimator.finish()
        if feedforward != "estimate":
            table.error("estimator", "no [environment.estimator] unless feedforward = "
                        "\"estimate\"", Described(f"feedforward = {feedforward!r}"))
    if feedforward == "known":
        if current is None:
            table.error("feedforward", "'none' without a current (there is nothing to feed "
                        "forward)", "known", "Add an [environment.current] table.")
        if not current.is_steady_uniform:
            table.error("feedforward", "'none' or 'estimate' for an expression current (the "
                        "known-current model needs a constant current)", "known")
    elif feedforward == "estimate":
        with table.building():
            observer = current_observer_class()
        _check_observer_options(observer, options, Table(options, table.file,
                                                          table.key_path("estimator")))
    table.finish()
    return Environment(current, disturbance, noise, feedforward, options)
