"""Checked reading of nested TOML tables: every error names the file and the key path.

A :class:`Table` wraps one TOML table; ``get`` reads a key with its expected type and range,
and ``finish`` rejects the keys nobody read (typos are errors, not silently ignored).
"""

from __future__ import annotations

import contextlib
import difflib
import math
from collections.abc import Callable, Iterator, Sequence
from typing import Any

from varact.errors import Described, ScenarioError, ValidationError

__all__ = ["MAX_MAGNITUDE", "MISSING", "Table"]


class _Missing:
    def __repr__(self) -> str:
        return "<missing>"


#: marker for a required key
MISSING: Any = _Missing()

#: largest magnitude of any number in a scenario file (the loader refuses larger ones)
MAX_MAGNITUDE = 1e12


def _type_name(value: object) -> str:
    if isinstance(value, bool):
        return f"a boolean ({value})"
    if isinstance(value, (int, float)):
        return f"a number ({value})"
    if isinstance(value, str):
        return f"a string ({value!r})"
    if isinstance(value, list):
        return f"an array of {len(value)} items"
    if isinstance(value, dict):
        return "a table"
    return type(value).__name__


class Table:
    """A TOML table being read.

    Parameters
    ----------
    data
        The parsed table.
    file
        The scenario file's path (for messages).
    prefix
        Dotted key path of this table inside the file (``""`` at the top).
    """

    def __init__(self, data: Any, file: str, prefix: str = ""):
        if not isinstance(data, dict):
            raise ScenarioError(file, prefix or "<top>", "a table", _type_name(data))
        self.data = data
        self.file = file
        self.prefix = prefix
        self._read: set[str] = set()

    def key_path(self, key: str) -> str:
        """Return the dotted path of ``key``."""
        return f"{self.prefix}.{key}" if self.prefix else key

    def error(self, key: str, expected: str, found: object, hint: str | None = None) -> None:
        """Raise a :class:`ScenarioError` for ``key``."""
        raise ScenarioError(self.file, self.key_path(key), expected, found, hint)

    def has(self, key: str) -> bool:
        """Whether ``key`` is present."""
        return key in self.data

    def _raw(self, key: str, default: Any) -> Any:
        self._read.add(key)
        if key not in self.data:
            if default is MISSING:
                near = difflib.get_close_matches(key, [k for k in self.data if k not in
                                                       self._read], n=1, cutoff=0.6)
                found = f"nothing, but an unknown key {near[0]!r}" if near else "nothing"
                hint = f"Did you mean {key!r} instead of {near[0]!r}?" if near else None
                raise ScenarioError(self.file, self.key_path(key), "this key (it is required)",
                                    Described(found), hint)
            return default
        return self.data[key]

    def number(self, key: str, default: Any = MISSING, *, low: float | None = None,
               high: float | None = None, low_open: bool = False,
               high_open: bool = False) -> float:
        """Read a finite number within optional bounds."""
        value = self._raw(key, default)
        if value is default and key not in self.data:
            return value
        if isinstance(value, bool) or not isinstance(value, (int, float)) \
                or not math.isfinite(value):
            self.error(key, "a finite number", Described(_type_name(value)))
        if abs(value) > MAX_MAGNITUDE:
            self.error(key, f"a number of magnitude <= MAX_MAGNITUDE = {MAX_MAGNITUDE:g}",
                       value, "Scenario numbers are SI values of a marine robot; larger ones "
                       "overflow the computations.")
        too_low = low is not None and (value <= low if low_open else value < low)
        too_high = high is not None and (value >= high if high_open else value > high)
        if too_low or too_high:
            left = "(" if low_open else "["
            right = ")" if high_open else "]"
            interval = f"{left}{'-inf' if low is None else f'{low:g}'}, " \
                       f"{'inf' if high is None else f'{high:g}'}{right}"
            self.error(key, f"a number in {interval}", value)
        return float(value)

    def integer(self, key: str, default: Any = MISSING, *, low: int | None = None,
                high: int | None = None) -> int:
        """Read an integer within optional bounds."""
        value = self._raw(key, default)
        if value is default and key not in self.data:
            return value
        if isinstance(value, bool) or not isinstance(value, int):
            self.error(key, "an integer", Described(_type_name(value)))
        if (low is not None and value < low) or (high is not None and value > high):
            self.error(key, f"an integer in [{low}, {high}]", value)
        return int(value)

    def string(self, key: str, default: Any = MISSING, *,
               choices: Sequence[str] | None = None) -> str:
        """Read a string, optionally one of ``choices``."""
        value = self._raw(key, default)
        if value is default and key not in self.data:
            return value
        if not isinstance(value, str):
            self.error(key, "a string", Described(_type_name(value)))
        if choices is not None and value not in choices:
            self.error(key, "one of " + ", ".join(repr(c) for c in choices), value)
        return value

    def boolean(self, key: str, default: Any = MISSING) -> bool:
        """Read a boolean."""
        value = self._raw(key, default)
        if value is default and key not in self.data:
            return value
        if not isinstance(value, bool):
            self.error(key, "true or false", Described(_type_name(value)))
        return value

    def vector(self, key: str, length: int | None = None, default: Any = MISSING) -> list[float]:
        """Read an array of finite numbers (of ``length`` items when given)."""
        value = self._raw(key, default)
        if value is default and key not in self.data:
            return value
        what = f"an array of {length} numbers" if length else "an array of numbers"
        if not isinstance(value, list):
            self.error(key, what, Described(_type_name(value)))
        if length is not None and len(value) != length:
            self.error(key, what, Described(f"{len(value)} items"))
        for item in value:
            if isinstance(item, bool) or not isinstance(item, (int, float)) \
                    or not math.isfinite(item):
                self.error(key, what, Described(f"an item that is {_type_name(item)}"))
            if abs(item) > MAX_MAGNITUDE:
                self.error(key, f"{what} of magnitude <= MAX_MAGNITUDE = {MAX_MAGNITUDE:g}",
                           item)
        return [float(item) for item in value]

    def strings(self, key: str, default: Any = MISSING) -> list[str]:
        """Read an array of strings."""
        value = self._raw(key, default)
        if value is default and key not in self.data:
            return value
        if not isinstance(value, list) or not all(isinstance(v, str) for v in value):
            self.error(key, "an array of strings", Described(_type_name(value)))
        return list(value)

    def table(self, key: str, default: Any = MISSING) -> Table:
        """Read a sub-table (an empty one when absent and ``default`` is ``{}``)."""
        value = self._raw(key, default)
        if not isinstance(value, dict):
            self.error(key, "a table", Described(_type_name(value)))
        return Table(value, self.file, self.key_path(key))

    def tables(self, key: str, default: Any = MISSING) -> list[Table]:
        """Read an array of tables (``[[key]]``)."""
        value = self._raw(key, default)
        if not isinstance(value, list) or not all(isinstance(v, dict) for v in value):
            self.error(key, "an array of tables ([[" + self.key_path(key) + "]])",
                       Described(_type_name(value)))
        return [Table(item, self.file, f"{self.key_path(key)}[{i}]")
                for i, item in enumerate(value)]

    def raw(self, key: str, default: Any = MISSING) -> Any:
        """Read a value without checking its type (the caller checks)."""
        return self._raw(key, default)

    @contextlib.contextmanager
    def building(self) -> Iterator[None]:
        """Re-raise a :class:`ValidationError` from building objects as a ScenarioError.

        The new error carries the file and this table's key path.
        """
        try:
            yield
        except ScenarioError:
            raise
        except ValidationError as error:
            key = error.name.split(".")[-1] if error.name else "<table>"
            raise ScenarioError(self.file, self.key_path(key), error.expected, error.found,
                                error.hint) from None

    def finish(self, allowed_extra: Callable[[str], bool] | None = None) -> None:
        """Raise on keys that were never read (unknown keys)."""
        for key in self.data:
            if key not in self._read and not (allowed_extra and allowed_extra(key)):
                known = sorted(self._read)
                near = difflib.get_close_matches(key, known, n=1, cutoff=0.6)
                guess = f"Did you mean {near[0]!r}? " if near else ""
                raise ScenarioError(self.file, self.key_path(key), "a known key",
                                    Described(f"unknown key {key!r}"),
                                    f"{guess}Known keys here: {', '.join(known) or '(none)'}.")
