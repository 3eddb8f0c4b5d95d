"""Scenario sections that build the plant: ``[vehicle]`` and ``[[efficiency]]``."""

from __future__ import annotations

import inspect

from varact.plant import (
    PRESETS,
    ConstantEfficiency,
    EfficiencySchedule,
    Fossen3DOF,
    LapierreAUV,
    RampEfficiency,
    RigidBody,
    SequenceEfficiency,
    SpeedDependentEfficiency,
    StepEfficiency,
    Thruster,
    Vehicle,
    VehicleEfficiency,
)
from varact.plant.efficiency import start_time
from varact.sim.schema import MAX_MAGNITUDE, Table

__all__ = ["build_efficiency", "build_vehicle"]

DYNAMICS_MODELS = ("rigid_body", "lapierre_auv", "fossen3dof", "supply_vessel")


def _preset_options(table: Table, preset: str) -> dict:
    factory = PRESETS[preset]
    parameters = inspect.signature(factory).parameters
    options = table.table("options", {})
    values = {}
    for key in list(options.data):
        if key not in parameters:
            options.error(key, f"an option of preset {preset!r}: "
                          + ", ".join(parameters), f"unknown key {key!r}")
        values[key] = options.number(key)
    options.finish()
    return values


def _thruster(table: Table) -> Thruster:
    common = {
        "f_min": table.number("f_min", high=0.0, high_open=True),
        "f_max": table.number("f_max", low=0.0),
        "dead_zone": table.number("dead_zone", 0.0, low=0.0),
        "rate_limit": table.number("rate_limit", None, low=0.0, low_open=True),
        "name": table.string("name", None),
    }
    if common["f_min"] >= common["f_max"]:
        table.error("f_min", f"a number < f_max = {common['f_max']:g}", common["f_min"])
    if table.has("radius") or table.has("bearing") or table.has("gamma"):
        thruster = Thruster.from_polar(table.number("radius", low=0.0), table.number("bearing"),
                                       table.number("gamma"), **common)
    else:
        thruster = Thruster(table.number("x"), table.number("y"), table.number("angle"),
                            **common)
    table.finish()
    return thruster


def _dynamics(table: Table):
    with table.building():  # errors of the model's checks name vehicle.dynamics.KEY
        return _build_dynamics(table)


def _build_dynamics(table: Table):
    model = table.string("model", choices=DYNAMICS_MODELS)
    if model == "rigid_body":
        dynamics = RigidBody(table.number("mass", low=0.0, low_open=True),
                             table.number("inertia", low=0.0, low_open=True))
    elif model == "lapierre_auv":
        names = inspect.signature(LapierreAUV).parameters
        values = {}
        for key in names:
            if key == "cross_terms":
                values[key] = table.boolean(key, False)
            elif table.has(key):
                values[key] = table.number(key)
        dynamics = LapierreAUV(**values)
    elif model == "supply_vessel":
        dynamics = Fossen3DOF.supply_vessel(coriolis=table.boolean("coriolis", True))
    else:
        def matrix(key: str):
            if not table.has(key):
                table.raw(key, None)
                return None
            rows = table.raw(key)
            if not (isinstance(rows, list) and len(rows) == 3
                    and all(isinstance(r, list) and len(r) == 3 for r in rows)):
                table.error(key, "a 3 x 3 array of numbers", rows)
            for row in rows:
                for item in row:
                    if isinstance(item, (int, float)) and not isinstance(item, bool) \
                            and abs(item) > MAX_MAGNITUDE:
                        table.error(key, f"entries of magnitude <= MAX_MAGNITUDE = "
                                    f"{MAX_MAGNITUDE:g}", item)
            return rows
        dynamics = Fossen3DOF(
            table.number("mass", low=0.0, low_open=True),
            table.number("inertia", low=0.0, low_open=True),
            added_mass=matrix("added_mass"),
            linear_damping=matrix("linear_damping"),
            quadratic_damping=matrix("quadratic_damping"),
            x_g=table.number("x_g", 0.0),
            coriolis=table.boolean("coriolis", True),
        )
    table.finish()
    return dynamics


def build_vehicle(table: Table) -> Vehicle:
    """Build the vehicle of a ``[vehicle]`` table: a preset, or thrusters plus dynamics."""
    if table.has("preset"):
        preset = table.string("preset", choices=sorted(PRESETS))
        vehicle = PRESETS[preset](**_preset_options(table, preset))
    else:
        thrusters = [_thruster(t) for t in table.tables("thrusters")]
        if not thrusters:
            table.error("thrusters", "at least one [[vehicle.thrusters]] table", "none")
        dynamics = _dynamics(table.table("dynamics"))
        vehicle = Vehicle(thrusters, dynamics, name=table.string("name", "custom"))
    table.finish()
    return vehicle


#: ``[[efficiency]] type`` values; "speed" is the former name of "surge-speed"
EFFICIENCY_TYPES = ("constant", "step", "ramp", "surge-speed", "ground-speed", "speed")


def _schedule(table: Table, n: int) -> tuple[int, EfficiencySchedule]:
    index = table.integer("thruster", low=0, high=n - 1)
    kind = table.string("type", choices=EFFICIENCY_TYPES)
    schedule: EfficiencySchedule
    if kind == "constant":
        schedule = ConstantEfficiency(table.number("value", low=0.0, high=1.0))
    elif kind == "step":
        schedule = StepEfficiency(table.number("time"), table.number("value", low=0.0, high=1.0),
                                  table.number("before", 1.0, low=0.0, high=1.0))
    elif kind == "ramp":
        t0 = table.number("t0")
        t1 = table.number("t1")
        if not t1 > t0:
            table.error("t1", f"a time > t0 = {t0:g}", t1)
        schedule = RampEfficiency(t0, t1, table.number("v0", 1.0, low=0.0, high=1.0),
                                  table.number("v1", 0.0, low=0.0, high=1.0))
    else:
        schedule = SpeedDependentEfficiency(
            table.number("critical_speed", low=0.0, low_open=True),
            table.number("minimum", 0.0, low=0.0, high=1.0),
            measure="ground" if kind == "ground-speed" else "surge")
    table.finish()
    return index, schedule


def build_efficiency(tables: list[Table], vehicle: Vehicle) -> VehicleEfficiency:
    """Combine the vehicle's own schedule with the scenario's ``[[efficiency]]`` entries.

    A thruster named in entries follows them; the others keep the vehicle's (e.g. the supply
    vessel's speed-dependent tunnel thrusters). Several entries of one thruster form a
    :class:`~varact.plant.SequenceEfficiency` (in file order, starts increasing): e.g. a step
    to 0 at 10 s, then a step back to 1 at 25 s.
    """
    mapping = dict(enumerate(vehicle.efficiency.schedules))
    grouped: dict[int, list[tuple[Table, EfficiencySchedule]]] = {}
    for table in tables:
        index, schedule = _schedule(table, vehicle.n_thrusters)
        grouped.setdefault(index, []).append((table, schedule))
    for index, entries in grouped.items():
        if len(entries) == 1:
            mapping[index] = entries[0][1]
            continue
        for (_, before), (table, schedule) in zip(entries, entries[1:], strict=False):
            start, previous = start_time(schedule), start_time(before)
            if not start > previous:
                key = "time" if table.has("time") else "t0" if table.has("t0") else "type"
                when = f"{previous:g} s" if previous > -float("inf") else "the start"
                table.error(key, f"a step or ramp of thruster {index} starting after its "
                            f"previous [[efficiency]] entry ({when})",
                            start if start > -float("inf") else table.data.get("type"),
                            "List a thruster's entries in time order; only the first may be "
                            "constant or speed-dependent.")
        mapping[index] = SequenceEfficiency([schedule for _, schedule in entries])
    return VehicleEfficiency(vehicle.n_thrusters, mapping)
