"""Scenario files (TOML): everything one closed-loop run needs, checked before anything runs.

The schema, section by section, is documented with a commented example in
``examples/schema.toml``. Loading validates every key (unknown keys, wrong types, out-of-range
values and missing sections are :class:`~varact.errors.ScenarioError`, which names the file and
the key path) and builds the objects, so a scenario that loads will run.
"""

from __future__ import annotations

import math
import sys
from dataclasses import dataclass, field
from pathlib import Path as FilePath
from typing import Any

from varact import allocation
from varact.errors import Described, ScenarioError, ValidationError
from varact.guidance import (
    AlongPath,
    ApproachAngle,
    Arc,
    Circle,
    Composite,
    FacePoint,
    FixedHeading,
    Line,
    Parametric,
    PathFollower,
    Spline,
    seed_test_curve,
)
from varact.plant import Vehicle, VehicleEfficiency
from varact.plant.dynamics import Dynamics
from varact.sim.budget import SPEED_RANGE, check_initial_position, check_run_budget
from varact.sim.loop import simulate
from varact.sim.metrics import MetricOptions
from varact.sim.result import SimulationResult
from varact.sim.scenario_environment import Environment, build_environment
from varact.sim.scenario_vehicle import build_efficiency, build_vehicle
from varact.sim.schema import MAX_MAGNITUDE, Table

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

__all__ = ["Scenario", "load_scenario", "parse_scenario", "parse_scenario_text",
           "read_scenario_text"]

PATH_TYPES = ("line", "circle", "arc", "composite", "parametric", "spline", "seed-curve")
LAWS = ("auto", "C", "C'", "vectoring")
ORIENTATIONS = ("none", "fixed", "face-point", "along-path")
#: smallest radius or segment length of a path [m] (below, curvatures overflow)
MIN_PATH_LENGTH = 1e-6
#: ``[expect]`` keys holding true / false
EXPECT_FLAGS = ("converges", "may_diverge", "saturates", "pinv_zeta_follows",
                "pinv_zeta_violates")
#: ``[expect]`` keys holding a size > 0 (a distance [m], an angle [rad], a duration [s])
EXPECT_SIZES = ("threshold", "tail", "settle_by", "orientation_error", "offset_at_least")
#: ``[expect]`` keys holding a time of the run, in [0, duration] [s]
EXPECT_TIMES = ("event_at", "orientation_dropped_at", "orientation_resumed_at")
#: law names of ``[expect] laws`` (the closed loop's ``law`` column)
EXPECT_LAWS = ("C+orientation", "C", "C'", "vectoring", "none")
#: event kinds of the closed loop (``[expect] expect_event``)
EVENT_KINDS = ("fault", "law-initial", "law-switch", "cannot-follow", "fallback", "path-end",
               "diverged")


@dataclass
class Scenario:
    """A loaded scenario: the objects of one run, and the allocators to compare.

    Attributes
    ----------
    name, description
        From ``[scenario]``.
    vehicle
        The vehicle, with the scenario's efficiency schedule.
    guidance_options
        Path, law and gains from ``[path]`` and ``[guidance]`` (see :meth:`guidance`).
    allocator
        Default allocator name; ``allocator_options`` its options.
    compare
        Allocators for ``varact compare`` when none are given on the command line.
    estimate
        The controller's efficiency estimate (None: the true efficiencies).
    initial_state, initial_s, duration, control_rate, integration_step, method
        Timing and start.
    effort, effort_linear
        Effort of the allocation problem.
    metric_options
        Metric thresholds.
    expect
        Expectations stated by the scenario (``[expect]``), used by the comparison suite.
    source
        The file it came from.
    environment
        The ``[environment]`` (current, disturbance, state noise, feed-forward); the
        ``vehicle`` is already in it.
    controller_model
        The controller's dynamics when they differ from the plant's (a
        :class:`~varact.plant.KnownCurrentModel` for ``feedforward = "known"``), else None.
    """

    name: str
    description: str
    vehicle: Vehicle
    guidance_options: dict[str, Any]
    allocator: str
    allocator_options: dict[str, Any]
    compare: list[str]
    estimate: VehicleEfficiency | None
    initial_state: list[float]
    initial_s: float | None
    duration: float
    control_rate: float
    integration_step: float | None
    method: str
    effort: str
    effort_linear: float
    metric_options: MetricOptions
    expect: dict[str, Any] = field(default_factory=dict)
    source: str = ""
    environment: Environment = field(default_factory=Environment)
    controller_model: Dynamics | None = None

    @property
    def controller_dynamics(self) -> Dynamics:
        """The dynamics the controller (and its guidance) believe."""
        return self.vehicle.dynamics if self.controller_model is None else self.controller_model

    def guidance(self, dynamics: Dynamics | None = None) -> PathFollower:
        """A fresh :class:`~varact.guidance.PathFollower` (it keeps state during a run).

        Built on ``dynamics`` (default :attr:`controller_dynamics`; a run with
        ``feedforward = "estimate"`` passes its observer's model).
        """
        o = self.guidance_options
        return PathFollower(
            o["path"], self.controller_dynamics if dynamics is None else dynamics,
            speed=o["speed"], orientation=o["orientation"],
            approach=ApproachAngle(o["theta_a"], o["k_delta"]),
            law_c_options={"k_nu": o["k_nu"], "k_psi": o["k_psi"], "k1": o["k1"],
                           "k0": o["k0"]},
            law_c_prime_options={"k_u": o["k_u"], "k1": o["c_prime_k1"], "k0": o["c_prime_k0"]},
            k_s=o["k_s"], end=o["end"], law=o["law"], forward_axis=o["forward_axis"])

    def run(self, allocator: str | None = None, options: dict[str, Any] | None = None,
            progress: bool | None = None, duration: float | None = None) -> SimulationResult:
        """Run the scenario with its allocator, or with ``allocator`` (and ``options``)."""
        name = allocator or self.allocator
        if options is None:
            options = self.allocator_options if name == self.allocator else {}
        controller_options = self.environment.controller_options()
        observer = controller_options.get("current_observer")
        # the guidance runs on the model the controller uses: the observer's, when estimating
        follower = self.guidance(None if observer is None
                                 else observer.bind(self.controller_dynamics))
        return simulate(
            self.vehicle, None, follower, name,
            initial_state=self.initial_state, duration=duration or self.duration,
            control_rate=self.control_rate, integration_step=self.integration_step,
            method=self.method, initial_s=self.initial_s,
            estimated_efficiency=self.estimate, allocator_options=options,
            effort=self.effort, effort_linear=self.effort_linear,
            metric_options=self.metric_options, progress=progress, label=self.name,
            controller_model=self.controller_model,
            controller_options=controller_options or None)


def _path(table: Table):
    kind = table.string("type", choices=PATH_TYPES)
    with table.building():
        if kind == "line":
            path = Line(table.vector("start", 2), table.vector("end", 2))
        elif kind == "circle":
            path = Circle(table.vector("center", 2), table.number("radius", low=MIN_PATH_LENGTH),
                          table.number("start_angle", 0.0), table.boolean("clockwise", False))
        elif kind == "arc":
            path = Arc(table.vector("center", 2), table.number("radius", low=MIN_PATH_LENGTH),
                       table.number("start_angle"), table.number("sweep"))
        elif kind == "composite":
            moves = []
            for move in table.tables("moves"):
                what = move.string("type", choices=("line", "arc"))
                if what == "line":
                    moves.append(("line", move.number("length", low=MIN_PATH_LENGTH)))
                else:
                    moves.append(("arc", move.number("radius", low=MIN_PATH_LENGTH),
                                  move.number("sweep")))
                move.finish()
            if not moves:
                table.error("moves", "at least one [[path.moves]] table", "none")
            path = Composite.build(table.vector("start", 2), table.number("heading", 0.0),
                                   moves, closed=table.boolean("closed", None))
        elif kind == "parametric":
            path = Parametric(table.string("x"), table.string("y"),
                              tuple(table.vector("t_range", 2)),
                              closed=table.boolean("closed", None))
        elif kind == "spline":
            points = table.raw("points")
            if not (isinstance(points, list) and all(
                    isinstance(p, list) and len(p) == 2 for p in points)):
                table.error("points", "an array of [x, y] pairs", points)
            for point in points:
                for item in point:
                    if isinstance(item, (int, float)) and not isinstance(item, bool) \
                            and abs(item) > MAX_MAGNITUDE:
                        table.error("points", f"coordinates of magnitude <= MAX_MAGNITUDE = "
                                    f"{MAX_MAGNITUDE:g} m", item)
            path = Spline(points, closed=table.boolean("closed", False))
        else:
            path = seed_test_curve(table.number("t_end", 4 * math.pi, low=0, low_open=True))
    end = table.string("at_end", "stop", choices=("stop", "hold", "error"))
    table.finish()
    return path, end


def _orientation(table: Table):
    kind = table.string("type", choices=ORIENTATIONS)
    with table.building():
        if kind == "none":
            target = None
        elif kind == "fixed":
            target = FixedHeading(table.number("heading"))
        elif kind == "face-point":
            target = FacePoint(table.vector("point", 2))
        else:
            target = AlongPath(table.number("offset", 0.0))
    table.finish()
    return target


def _guidance(table: Table, path, end: str) -> dict[str, Any]:
    positive = {"low": 0.0, "low_open": True}
    options: dict[str, Any] = {"path": path, "end": end}
    options["law"] = table.string("law", "auto", choices=LAWS)
    options["speed"] = table.number("speed", 1.0, low=SPEED_RANGE[0], high=SPEED_RANGE[1])
    for key, default in (("k_nu", 2.0), ("k_psi", 2.0), ("k_s", 1.0), ("k_delta", 1.0),
                         ("k1", 2.0), ("k0", 1.0), ("k_u", 2.0), ("c_prime_k1", 2.0),
                         ("c_prime_k0", 1.0)):
        options[key] = table.number(key, default, **positive)
    options["theta_a"] = table.number("theta_a", math.pi / 2, low=0.0, high=math.pi / 2 + 1e-12,
                                      low_open=True)
    options["forward_axis"] = table.number("forward_axis", 0.0)
    options["orientation"] = _orientation(table.table("orientation")) \
        if table.has("orientation") else None
    table.finish()
    return options


def _allocation(table: Table) -> tuple[str, dict[str, Any], list[str], str, float]:
    known = allocation.available()
    name = table.string("allocator", "qp", choices=known)
    options_table = table.table("options", {})
    options = {key: options_table.raw(key) for key in list(options_table.data)}
    with options_table.building():
        try:
            allocation.get(name, **options)
        except (TypeError, KeyError) as error:
            options_table.error(next(iter(options), "<options>"),
                                f"an option of allocator {name!r}", str(error))
    options_table.finish()
    compare = table.strings("compare", [name])
    if not compare:
        table.error("compare", "at least one allocator name", Described("an empty array"),
                    "Leave the key out to compare the scenario's allocator alone.")
    for item in compare:
        if item not in known:
            table.error("compare", "allocator names among " + ", ".join(known), item)
    effort = table.string("effort", "efficiency", choices=("efficiency", "uniform"))
    effort_linear = table.number("effort_linear", 0.0, low=0.0)
    table.finish()
    return name, options, compare, effort, effort_linear


def _expect(table: Table, duration: float) -> dict[str, Any]:
    """The ``[expect]`` section: known keys with checked types and ranges."""
    expect: dict[str, Any] = {}
    for key in EXPECT_FLAGS:
        if table.has(key):
            expect[key] = table.boolean(key)
    for key in EXPECT_SIZES:
        if table.has(key):
            expect[key] = table.number(key, low=0.0, low_open=True)
    for key in EXPECT_TIMES:
        if table.has(key):
            expect[key] = table.number(key, low=0.0, high=duration)
    if table.has("laws"):
        expect["laws"] = table.strings("laws")
        for law in expect["laws"]:
            if law not in EXPECT_LAWS:
                table.error("laws", "law names among " + ", ".join(EXPECT_LAWS), law)
    if table.has("hold_limits"):
        expect["hold_limits"] = table.strings("hold_limits")
        known = allocation.available()
        for name in expect["hold_limits"]:
            if name not in known:
                table.error("hold_limits", "allocator names among " + ", ".join(known), name)
    if table.has("expect_event"):
        expect["expect_event"] = table.string("expect_event", choices=EVENT_KINDS)
    table.finish()
    return expect


def _initial(table: Table) -> tuple[list[float], float | None]:
    if table.has("state"):
        state = table.vector("state", 6)
    else:
        state = [table.number(key, 0.0) for key in ("x", "y", "theta_m", "u", "v", "r")]
    s = table.number("s", None)
    table.finish()
    return state, s


def _check_budget(top: Table, duration: float, control_rate: float,
                  integration_step: float | None, n_thrusters: int,
                  initial_state: list[float]) -> None:
    """The run's size and start within :mod:`varact.sim.budget`, errors at their keys."""
    substeps = 1.0 if integration_step is None else (1.0 / control_rate) / integration_step
    try:
        check_run_budget(duration, control_rate, max(1.0, substeps), n_thrusters)
    except ValidationError as error:
        raise ScenarioError(top.file, f"scenario.{error.name}", error.expected, error.found,
                            error.hint) from None
    try:
        check_initial_position(initial_state[0], initial_state[1])
    except ValidationError as error:
        key = "initial.state" if top.table("initial", {}).has("state") else "initial.x"
        raise ScenarioError(top.file, key, error.expected, error.found, error.hint) from None


def parse_scenario(data: dict[str, Any], source: str = "<scenario>") -> Scenario:
    """Build a :class:`Scenario` from parsed TOML ``data``; errors name ``source``."""
    top = Table(data, source)
    head = top.table("scenario")
    name = head.string("name")
    description = head.string("description", "")
    duration = head.number("duration", low=0.0, low_open=True)
    control_rate = head.number("control_rate", 100.0, low=0.0, low_open=True)
    integration_step = head.number("integration_step", None, low=0.0, low_open=True)
    method = head.string("integrator", "rk4", choices=("rk4", "rk2", "adaptive"))
    head.finish()
    vehicle_table = top.table("vehicle")
    with vehicle_table.building():
        vehicle = build_vehicle(vehicle_table)
    efficiency_tables = top.tables("efficiency", [])
    vehicle = vehicle.with_efficiency(build_efficiency(efficiency_tables, vehicle))
    environment = Environment()
    if top.has("environment"):
        environment = build_environment(top.table("environment"), vehicle.dynamics)
    vehicle = environment.plant(vehicle)
    with top.table("environment", {}).building():
        controller_model = environment.controller_model(vehicle.dynamics)
    estimate = None
    if top.has("estimate"):
        estimate_tables = top.tables("estimate")
        estimate = build_efficiency(estimate_tables, vehicle)
    path, end = _path(top.table("path"))
    guidance_options = _guidance(top.table("guidance", {}), path, end)
    allocator, options, compare, effort, effort_linear = _allocation(
        top.table("allocation", {}))
    initial_state, initial_s = _initial(top.table("initial", {}))
    _check_budget(top, duration, control_rate, integration_step, vehicle.n_thrusters,
                  initial_state)
    if integration_step is not None:
        ratio = (1.0 / control_rate) / integration_step
        if abs(ratio - round(ratio)) > 1e-9 * ratio or round(ratio) < 1:
            head.error("integration_step", f"a divisor of the control period "
                       f"{1.0 / control_rate:g} s", integration_step)
    metrics_table = top.table("metrics", {})
    metric_options = MetricOptions(
        settle_threshold=metrics_table.number("settle_threshold", 0.05, low=0, low_open=True),
        divergence_bound=metrics_table.number("divergence_bound", 100.0, low=0, low_open=True),
        fault_window=metrics_table.number("fault_window", 2.0, low=0, low_open=True),
    )
    metrics_table.finish()
    expect = _expect(top.table("expect", {}), duration)
    top.finish()
    scenario = Scenario(name, description, vehicle, guidance_options, allocator, options,
                        compare, estimate, initial_state, initial_s, duration, control_rate,
                        integration_step, method, effort, effort_linear, metric_options,
                        expect, source, environment, controller_model)
    try:  # the guidance must be constructible (e.g. law C' on a model without preference)
        scenario.guidance()
    except ValidationError as error:
        raise ScenarioError(source, "guidance", "a guidance the vehicle supports", str(error)
                            ) from None
    return scenario


def parse_scenario_text(text: str, source: str = "<scenario>") -> Scenario:
    """Parse TOML ``text`` and build its :class:`Scenario`; every failure names ``source``.

    Raises
    ------
    ScenarioError
        On invalid TOML, any invalid key, or anything else that fails while the scenario is
        read and built (too deep nesting, absurd values, ...): a scenario file is untrusted
        input, and its failures are clean errors naming the file, never tracebacks.
    """
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as error:
        raise ScenarioError(source, "<syntax>", "valid TOML", str(error)) from None
    except RecursionError:
        raise ScenarioError(source, "<syntax>", "TOML nested at most a few hundred levels deep",
                            Described("nesting too deep to parse")) from None
    try:
        return parse_scenario(data, source)
    except ScenarioError:
        raise
    except ValidationError as error:
        raise ScenarioError(source, error.name or "<file>", error.expected, error.found,
                            error.hint) from None
    except (RecursionError, MemoryError, OverflowError, ArithmeticError, ValueError,
            TypeError, KeyError, IndexError) as error:
        raise ScenarioError(source, "<file>", "a scenario varact can build",
                            Described(f"{type(error).__name__}: {error}")) from None


def read_scenario_text(path: str | FilePath) -> str:
    """The text of a scenario file.

    Raises
    ------
    ScenarioError
        On an unreadable file or one that is not UTF-8 text (naming the file).
    """
    source = str(path)
    try:
        raw = FilePath(path).read_bytes()
    except OSError as error:
        raise ScenarioError(source, "<file>", "a readable TOML file", str(error)) from None
    try:
        return raw.decode("utf-8")
    except UnicodeDecodeError as error:
        raise ScenarioError(source, "<file>", "a UTF-8 text file",
                            Described(f"invalid UTF-8 at byte {error.start}")) from None


def load_scenario(path: str | FilePath) -> Scenario:
    """Read and check a scenario file.

    Raises
    ------
    ScenarioError
        On an unreadable file, a file that is not UTF-8 text, invalid TOML or any invalid key
        (the message names the file and the key path).
    """
    return parse_scenario_text(read_scenario_text(path), str(path))
