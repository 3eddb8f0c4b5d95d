"""The size of a run, checked before anything is allocated: steps, integration work, memory.

A scenario file is untrusted input, and so are the arguments of
:func:`~varact.sim.loop.simulate`: a duration of ``1e12`` s at 100 Hz would need a 728 TiB
time series, an integration step of ``1e-300`` s would never finish, and a start ``1e300`` m
away overflows the first distance. :func:`check_run_budget` turns these into a
:class:`~varact.errors.ValidationError` naming the parameter and the limit it exceeds, before
the run allocates or integrates anything. The limits are module constants (change them here
for a bigger machine).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

from varact.errors import Described, ValidationError

__all__ = [
    "BYTES_PER_STEP_BASE",
    "BYTES_PER_STEP_THRUSTER",
    "MAX_CONTROL_STEPS",
    "MAX_INTEGRATION_STEPS",
    "MAX_MEMORY_BYTES",
    "MAX_POSITION",
    "SPEED_RANGE",
    "RunBudget",
    "check_initial_position",
    "check_run_budget",
]

#: most control steps one run may take
MAX_CONTROL_STEPS = 10_000_000
#: most plant integration steps (control steps x integration steps per control period)
MAX_INTEGRATION_STEPS = 100_000_000
#: most memory the recorded time series of one run may need [bytes] (2 GiB)
MAX_MEMORY_BYTES = 2 * 1024**3
#: largest accepted distance of the initial position from the origin [m]
MAX_POSITION = 1e8
#: accepted range of a scenario's speed reference [m/s] (a subnormal speed such as 5e-324
#: underflows to zero in the guidance's products)
SPEED_RANGE = (1e-6, 1e3)

#: estimated bytes per control step, independent of the thruster count: 15 state and path
#: scalars, up to 15 task columns, the status and law columns (8 bytes each), held three
#: times (the recorder, the DataFrame, the metrics' temporaries)
BYTES_PER_STEP_BASE = 3 * 8 * 34
#: estimated bytes per control step and thruster: command, thrust, efficiency and estimate
#: (8 bytes each) and the saturation flag (1 byte), held three times
BYTES_PER_STEP_THRUSTER = 3 * (4 * 8 + 1)


@dataclass(frozen=True)
class RunBudget:
    """What a run needs: control steps, integration steps and memory [bytes]."""

    control_steps: int
    integration_steps: int
    memory_bytes: int


def _size(number: float) -> str:
    for unit, scale in (("TiB", 1024**4), ("GiB", 1024**3), ("MiB", 1024**2)):
        if number >= scale:
            return f"{number / scale:.3g} {unit}"
    return f"{number:.0f} bytes"


def check_run_budget(duration: float, control_rate: float, substeps: float = 1,
                     n_thrusters: int = 1, *,
                     initial_position: Sequence[float] | None = None) -> RunBudget:
    """Check that a run of ``duration`` s at ``control_rate`` Hz fits the limits.

    Parameters
    ----------
    duration
        Simulated time [s], > 0.
    control_rate
        Control frequency [Hz], > 0.
    substeps
        Integration steps per control period (``1 / (control_rate * integration_step)``).
    n_thrusters
        Number of thrusters (the time series has a few columns per thruster).
    initial_position
        Optional ``(x, y, ...)`` of the initial state [m], checked by
        :func:`check_initial_position`.

    Returns
    -------
    RunBudget
        The control steps, integration steps and estimated memory of the run.

    Raises
    ------
    ValidationError
        Naming ``duration`` / ``control_rate`` / ``integration_step`` when the run has less
        than one control step, more than :data:`MAX_CONTROL_STEPS` control steps, more than
        :data:`MAX_INTEGRATION_STEPS` integration steps, or needs more than
        :data:`MAX_MEMORY_BYTES` for its time series; naming ``initial_state`` for a start
        beyond :data:`MAX_POSITION`.
    """
    if initial_position is not None:
        check_initial_position(float(initial_position[0]), float(initial_position[1]))
    steps = duration * control_rate
    if not math.isfinite(steps) or steps > MAX_CONTROL_STEPS:
        raise ValidationError(
            "duration", f"at most MAX_CONTROL_STEPS = {MAX_CONTROL_STEPS:,} control steps "
            "(duration x control_rate)",
            Described(f"{duration:g} s at {control_rate:g} Hz = {steps:.3g} steps"),
            "Shorten the duration or lower the control rate (limits in varact.sim.budget).")
    if steps < 1.0 - 1e-9:
        raise ValidationError(
            "control_rate", "at least one control step in the run (control_rate >= "
            "1 / duration)", Described(f"{control_rate:g} Hz over {duration:g} s = "
                                       f"{steps:.3g} steps"),
            "Raise the control rate or lengthen the run.")
    control_steps = max(1, round(steps))
    integration = float(control_steps) * float(substeps)
    if not integration <= MAX_INTEGRATION_STEPS:  # also refuses inf and NaN
        raise ValidationError(
            "integration_step", f"at most MAX_INTEGRATION_STEPS = {MAX_INTEGRATION_STEPS:,} "
            "integration steps in the run",
            Described(f"{substeps:.3g} steps per control period x {control_steps:,} control "
                      f"steps = {integration:.3g}"),
            "Use a longer integration step (or none: one step per control period).")
    memory = control_steps * (BYTES_PER_STEP_BASE + BYTES_PER_STEP_THRUSTER * n_thrusters)
    if memory > MAX_MEMORY_BYTES:
        raise ValidationError(
            "duration", f"a run whose time series fits MAX_MEMORY_BYTES = "
            f"{_size(MAX_MEMORY_BYTES)}",
            Described(f"{control_steps:,} control steps x {n_thrusters} thrusters, about "
                      f"{_size(memory)}"),
            "Shorten the duration or lower the control rate (limits in varact.sim.budget).")
    return RunBudget(control_steps, int(integration), int(memory))


def check_initial_position(x: float, y: float, name: str = "initial_state") -> None:
    """Refuse an initial position farther than :data:`MAX_POSITION` from the origin [m]."""
    distance = math.hypot(x, y)
    if not distance <= MAX_POSITION:
        raise ValidationError(name, f"a position within MAX_POSITION = {MAX_POSITION:g} m of "
                              "the origin", Described(f"(x, y) = ({x:g}, {y:g}) m"),
                              "Express positions in a local frame near the path.")
