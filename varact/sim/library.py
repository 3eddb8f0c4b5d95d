"""The scenario library: the named scenarios the allocator comparison suite runs.

The library lives in ``varact/scenarios/library/`` (package data), one TOML file per scenario,
file stem = scenario name. Each file states, in its free-form ``[expect]`` table, what a
correct run must show; the comparison suite (``tests/comparison``) checks those statements
and ``varact compare --all`` tabulates the metrics.

Keys of ``[expect]`` (all optional):

=========================  ==================================================================
key                        meaning
=========================  ==================================================================
``converges``              ``qp`` and ``hqp`` settle: |y1| < ``[metrics] settle_threshold``
``threshold``              bound on |y1| over the last ``tail`` seconds [m]
``tail``                   length of that window [s] (default 5)
``settle_by``              latest acceptable settling time [s]
``laws``                   sequence of guidance modes (``"C+orientation"``, ``"C"``,
                           ``"C'"``, ``"none"``) a run with ``qp`` / ``hqp`` goes through
``orientation_error``      bound on |orientation error| at the end of the orientation phase
                           [rad]
``orientation_dropped_at`` time the orientation task disappears (a fault) [s]
``orientation_resumed_at`` time it reappears (a thruster returns) [s]
``saturates``              ``qp`` / ``hqp`` spend time at a thrust limit
``hold_limits``            allocators that must show zero limit, rate and dead-zone
                           violations
``pinv_zeta_follows``      the report's unconstrained allocator follows the path (as the
                           report says it does)
``pinv_zeta_violates``     ... and asks for forces beyond the limits (recorded as violations)
``expect_event``           an event kind the run must raise (e.g. ``"cannot-follow"``)
``event_at``               when [s]
``offset_at_least``        |y1| over the last ``tail`` seconds reaches at least this [m] with
                           every allocator: a model that leaves a steady offset (e.g. a
                           still-water model in a current)
=========================  ==================================================================
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path

from varact.errors import ValidationError
from varact.sim.scenario import Scenario, load_scenario

__all__ = ["EXPECT_KEYS", "library_folder", "library_scenarios", "load_library"]

#: the ``[expect]`` keys the suite understands (others are rejected by the suite's tests)
EXPECT_KEYS = (
    "converges", "threshold", "tail", "settle_by", "laws", "orientation_error",
    "orientation_dropped_at", "orientation_resumed_at", "saturates", "hold_limits",
    "pinv_zeta_follows", "pinv_zeta_violates", "expect_event", "event_at", "offset_at_least",
)


def library_folder() -> Path:
    """Folder of the library's TOML files (inside the installed package)."""
    return Path(str(resources.files("varact") / "scenarios" / "library"))


def library_scenarios() -> dict[str, Path]:
    """Scenario name -> file path, sorted by name."""
    folder = library_folder()
    return {path.stem: path for path in sorted(folder.glob("*.toml"))}


def load_library(name: str) -> Scenario:
    """Load the library scenario called ``name``.

    Raises
    ------
    ValidationError
        (a ``ValueError``) naming ``name`` when there is no such scenario.
    """
    scenarios = library_scenarios()
    if not isinstance(name, str) or name not in scenarios:
        raise ValidationError("name", "the name of a library scenario: " + ", ".join(scenarios),
                              name)
    return load_scenario(scenarios[name])
