"""The exception tree of varact.

Every error raised on bad input derives from :class:`VaractError`, and the ones caused by a
wrong value also derive from :class:`ValueError`, so ``except ValueError`` works as users expect.
Messages name the parameter, what was expected and what was found, and where possible say how to
fix the problem.

Hierarchy
---------
- ``VaractError``
    - ``ValidationError`` (also ``ValueError``): a parameter has the wrong type, shape or value.
        - ``ScenarioError``: a scenario file is malformed (carries the file and key path).
    - ``GuidanceError``: guidance cannot produce tasks.
        - ``LawUnavailableError`` (also ``ValueError``): a law cannot work with this vehicle or
          actuation (e.g. law C' on a model with no preferential direction).
        - ``PathEndReached``: an open path was exhausted and the end behaviour is ``"error"``.
    - ``AllocationError``: an allocation problem or allocator is wrong.
        - ``UnknownAllocatorError`` (also ``KeyError``): a name not in the registry.
        - ``SolverError``: a QP backend failed (allocators catch it and fall back).
        - ``PluginError``: a third-party allocator raised or returned non-finite forces.
"""

from __future__ import annotations

__all__ = [
    "AllocationError",
    "Described",
    "GuidanceError",
    "LawUnavailableError",
    "PathEndReached",
    "PluginError",
    "ScenarioError",
    "SolverError",
    "UnknownAllocatorError",
    "ValidationError",
    "VaractError",
]


class VaractError(Exception):
    """Base class of every error raised by varact."""


class ValidationError(VaractError, ValueError):
    """A parameter has the wrong type, shape or value.

    Parameters
    ----------
    name
        The parameter's name, as the user wrote it (e.g. ``"thrusters[2].f_min"``).
    expected
        What was expected, in words (e.g. ``"a finite number < f_max = 10.0"``).
    found
        What was found (it is shown with ``repr``-like formatting).
    hint
        Optional: how to fix it.
    """

    def __init__(self, name: str, expected: str, found: object, hint: str | None = None):
        self.name = name
        self.expected = expected
        self.found = found
        self.hint = hint
        message = f"{name}: expected {expected}, found {_show(found)}"
        if hint:
            message += f". {hint}"
        super().__init__(message)


class ScenarioError(ValidationError):
    """A scenario file is malformed.

    Parameters
    ----------
    path
        The file.
    key
        The dotted key path inside the file (e.g. ``"vehicle.thrusters[1].f_max"``).
    expected, found, hint
        As for :class:`ValidationError`.
    """

    def __init__(
        self,
        path: str,
        key: str,
        expected: str,
        found: object,
        hint: str | None = None,
    ):
        self.path = path
        self.key = key
        super().__init__(f"{path}: {key}", expected, found, hint)


class GuidanceError(VaractError):
    """Guidance cannot produce tasks for the current state."""


class LawUnavailableError(GuidanceError, ValueError):
    """A guidance law cannot work with this vehicle model or actuation."""


class PathEndReached(GuidanceError):
    """The virtual target reached the end of an open path whose end behaviour is ``"error"``."""


class AllocationError(VaractError):
    """An allocation problem or allocator is wrong."""


class UnknownAllocatorError(AllocationError, KeyError):
    """A name that is not in the allocator registry."""

    def __str__(self) -> str:  # KeyError would quote the message
        return str(self.args[0]) if self.args else ""


class SolverError(AllocationError):
    """A QP backend failed or returned an unusable solution."""


class PluginError(AllocationError):
    """A third-party allocator raised, or returned non-finite or mis-shaped forces."""


class Described(str):
    """A found value already described in words: shown without quotes in messages."""

    def __repr__(self) -> str:
        return str(self)


def _show(found: object, limit: int = 120) -> str:
    """Format a found value compactly for an error message."""
    try:
        import numpy as np

        if isinstance(found, np.ndarray):
            text = np.array2string(found, precision=6, threshold=12)
            text = f"array of shape {found.shape}: {text}"
        else:
            text = repr(found)
    except Exception:  # pragma: no cover - formatting must never fail
        text = object.__repr__(found)
    if len(text) > limit:
        text = text[: limit - 3] + "..."
    return text
