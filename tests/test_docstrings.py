"""Every name a NumPy-style ``Parameters`` section documents is a parameter of its callable.

The API reference (mkdocs with griffe, built with warnings as errors in CI) refuses a
documented parameter the signature does not have; so does a reader. A paragraph left inside a
``Parameters`` section reads as parameters too, and is caught here.
"""

from __future__ import annotations

import importlib
import inspect
import pkgutil
import re

import varact

_SECTION = re.compile(r"^Parameters\n-{3,}\n", re.M)
_UNDERLINE = re.compile(r"^-{3,}$")


def _documented(doc: str) -> list[str]:
    """Names of a docstring's ``Parameters`` entries (``a, b : type`` gives a and b)."""
    match = _SECTION.search(doc)
    if match is None:
        return []
    names: list[str] = []
    indent = None
    for line in doc[match.end():].split("\n"):
        if not line.strip():
            continue
        depth = len(line) - len(line.lstrip())
        if indent is None:
            indent = depth
        if depth < indent:
            break
        if depth == indent:
            if _UNDERLINE.match(line.strip()):  # the next section's underline: its title
                names.pop()
                break
            head = line.strip().split(" : ")[0]
            names.extend(name.strip().lstrip("*") for name in head.split(","))
    return names


def _callables():
    for info in pkgutil.walk_packages(varact.__path__, "varact."):
        if info.name.endswith("__main__"):
            continue
        module = importlib.import_module(info.name)
        for name, obj in vars(module).items():
            if getattr(obj, "__module__", None) != module.__name__:
                continue
            if inspect.isfunction(obj):
                yield f"{module.__name__}.{name}", obj, obj
            elif inspect.isclass(obj):
                yield f"{module.__name__}.{name}", obj.__init__, obj
                for method_name, method in vars(obj).items():
                    if inspect.isfunction(method):
                        yield f"{module.__name__}.{name}.{method_name}", method, method


def test_documented_parameters_are_in_the_signatures():
    wrong = []
    checked = 0
    for label, function, documented in _callables():
        doc = inspect.getdoc(documented)
        names = _documented(doc) if doc else []
        if not names:
            continue
        try:
            parameters = set(inspect.signature(function).parameters)
        except (TypeError, ValueError):
            continue
        checked += 1
        wrong.extend(f"{label}: {name!r}" for name in names if name and name not in parameters)
    assert checked > 100  # the walk did reach the package's documented callables
    assert not wrong, "documented but not in the signature:\n" + "\n".join(wrong)


def test_the_parser_reads_entries_and_stops_at_the_next_section():
    doc = ("Summary.\n\nParameters\n----------\nx, y : float\n    Coordinates.\n"
           "speed\n    [m/s].\n\nReturns\n-------\nfloat\n    The value.\n")
    assert _documented(doc) == ["x", "y", "speed"]
    stray = "Parameters\n----------\nx\n    A value.\n\nA paragraph, left here.\n"
    assert _documented(stray) == ["x", "A paragraph", "left here."]
