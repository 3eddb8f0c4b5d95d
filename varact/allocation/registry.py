"""The allocator registry: names -> factories, plus third-party entry points.

``available()`` lists the names, ``get(name, **options)`` builds an allocator, and
``register(name, factory)`` adds one. A third-party package adds allocators without touching
varact by declaring an entry point in the group ``varact.allocators`` whose object is a factory
(an :class:`~varact.allocation.Allocator` subclass, or any callable returning an allocator, an
object with ``allocate(problem)``, or a function ``problem -> forces``)::

    [project.entry-points."varact.allocators"]
    my-mixer = "my_package.mixer:MyMixer"
"""

from __future__ import annotations

import inspect
from collections.abc import Callable
from importlib import metadata
from typing import Any

from varact.allocation.base import Allocator, FunctionAllocator
from varact.errors import PluginError, UnknownAllocatorError, ValidationError

__all__ = ["ENTRY_POINT_GROUP", "available", "get", "register", "unregister"]

#: Entry-point group scanned for third-party allocators.
ENTRY_POINT_GROUP = "varact.allocators"

_FACTORIES: dict[str, Callable[..., Any]] = {}
_BROKEN: dict[str, str] = {}
_entry_points_loaded = False


def register(name: str, factory: Callable[..., Any], *, replace: bool = False) -> None:
    """Register ``factory`` under ``name``.

    Parameters
    ----------
    name
        The name users pass to :func:`get` (e.g. ``"my-mixer"``).
    factory
        An :class:`Allocator` subclass, or a callable taking the options as keyword arguments
        and returning an allocator (or an object with ``allocate(problem)``, or a function
        ``problem -> forces``).
    replace
        Allow replacing an existing registration.
    """
    if not isinstance(name, str) or not name:
        raise ValidationError("name", "a non-empty string", name)
    if not callable(factory):
        raise ValidationError(f"factory for {name!r}", "a callable", factory)
    if name in _FACTORIES and not replace:
        raise ValidationError(
            "name", "a name not registered yet", name, "Pass replace=True to override it."
        )
    _FACTORIES[name] = factory
    _BROKEN.pop(name, None)


def unregister(name: str) -> None:
    """Remove ``name`` from the registry (no error if absent)."""
    _FACTORIES.pop(name, None)


def _load_entry_points() -> None:
    global _entry_points_loaded
    if _entry_points_loaded:
        return
    _entry_points_loaded = True
    for entry in metadata.entry_points(group=ENTRY_POINT_GROUP):
        if entry.name in _FACTORIES:
            continue
        try:
            _FACTORIES[entry.name] = entry.load()
        except Exception as exc:  # a broken plug-in must not break the registry
            _BROKEN[entry.name] = f"{entry.value}: {type(exc).__name__}: {exc}"


def available() -> list[str]:
    """Return the registered allocator names, sorted (built-ins and entry points)."""
    _load_entry_points()
    return sorted(_FACTORIES)


def get(name: str, **options: Any) -> Allocator:
    """Build the allocator registered as ``name`` with ``options``.

    Raises
    ------
    UnknownAllocatorError
        ``name`` is not registered; the message lists the known names.
    ValidationError
        An option the allocator does not take, or a bad option value.
    PluginError
        A third-party factory failed to load or to build.
    """
    _load_entry_points()
    if name in _BROKEN:
        raise PluginError(f"allocator {name!r} failed to load: {_BROKEN[name]}")
    factory = _FACTORIES.get(name)
    if factory is None:
        known = ", ".join(sorted(_FACTORIES))
        raise UnknownAllocatorError(
            f"unknown allocator {name!r}; known allocators: {known}. "
            "Third-party allocators register through the entry-point group "
            f"{ENTRY_POINT_GROUP!r} or varact.allocation.register()."
        )
    _check_options(name, factory, options)
    try:
        made = factory(**options)
    except (ValidationError, UnknownAllocatorError):
        raise
    except Exception as exc:
        if isinstance(factory, type) and issubclass(factory, Allocator):
            raise
        raise PluginError(
            f"allocator {name!r} failed to build: {type(exc).__name__}: {exc}"
        ) from exc
    if isinstance(made, Allocator):
        if made.name == "custom":
            made.name = name  # type: ignore[misc]
        return made
    if callable(made) or hasattr(made, "allocate"):
        respects = bool(getattr(made, "respects_limits", True))
        return FunctionAllocator(made, name=name, respects_limits=respects)
    raise PluginError(
        f"allocator {name!r}: factory returned {type(made).__name__}, expected an Allocator, "
        "an object with allocate(problem), or a function problem -> forces"
    )


def _check_options(name: str, factory: Callable[..., Any], options: dict[str, Any]) -> None:
    try:
        signature = inspect.signature(factory)
    except (TypeError, ValueError):
        return
    params = signature.parameters.values()
    if any(p.kind is inspect.Parameter.VAR_KEYWORD for p in params):
        return
    accepted = [
        p.name
        for p in params
        if p.kind in (inspect.Parameter.KEYWORD_ONLY, inspect.Parameter.POSITIONAL_OR_KEYWORD)
    ]
    unknown = sorted(set(options) - set(accepted))
    if unknown:
        raise ValidationError(
            f"options of allocator {name!r}",
            f"only {accepted}" if accepted else "no options",
            unknown,
            "Check the spelling of the option names.",
        )
