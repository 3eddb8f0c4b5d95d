"""Key paths into a parsed scenario file: ``efficiency[0].time``, ``initial.state[1]``.

A key path is a dotted sequence of TOML keys, each optionally followed by ``[i]`` indexes into
an array (of tables or of numbers). :func:`set_key` writes a value at a key path in a nested
dict/list structure (the parsed TOML); it creates missing tables on the way (so
``allocation.options.solver`` works on a scenario with no ``[allocation.options]``) but never
creates array items: an index must exist. Whether the key is one the scenario loader knows is
the loader's business (it rejects unknown keys, naming them).
"""

from __future__ import annotations

import re
from typing import Any

from varact.errors import Described, ValidationError

__all__ = ["parse_key_path", "set_key"]

_SEGMENT = re.compile(r"^([A-Za-z0-9_-]+)((?:\[\d+\])*)$")
_INDEX = re.compile(r"\[(\d+)\]")


def parse_key_path(name: str, path: str) -> list[str | int]:
    """Split ``path`` into keys (str) and array indexes (int).

    Parameters
    ----------
    name
        What ``path`` is, for the error message (e.g. ``"sweep.parameters[0].key"``).
    path
        The key path.

    Raises
    ------
    ValidationError
        Naming ``name`` when ``path`` is not a key path.
    """
    if not isinstance(path, str) or not path:
        raise ValidationError(name, "a key path such as 'efficiency[0].time'", path)
    tokens: list[str | int] = []
    for segment in path.split("."):
        match = _SEGMENT.match(segment)
        if match is None:
            raise ValidationError(name, "a key path such as 'efficiency[0].time' (keys of "
                                  "letters, digits, '_' or '-', each with optional [i])", path)
        tokens.append(match.group(1))
        tokens += [int(index) for index in _INDEX.findall(match.group(2))]
    return tokens


def _where(tokens: list[str | int]) -> str:
    text = ""
    for token in tokens:
        text += f"[{token}]" if isinstance(token, int) else (f".{token}" if text else token)
    return text


def set_key(data: dict[str, Any], name: str, path: str, value: Any) -> None:
    """Set ``value`` at key ``path`` inside ``data`` (modified in place).

    Raises
    ------
    ValidationError
        Naming ``name`` and the key path when an index is out of range or a key path goes
        through a value that is not a table or an array.
    """
    tokens = parse_key_path(name, path)
    node: Any = data
    for depth, token in enumerate(tokens):
        last = depth == len(tokens) - 1
        here = _where(tokens[:depth]) or "the top level"
        if isinstance(token, int):
            if not isinstance(node, list):
                raise ValidationError(name, f"a key path whose {here} is an array (to index "
                                      f"with [{token}])", Described(f"{path!r}: {here} is "
                                      f"{_kind(node)}"))
            if token >= len(node):
                raise ValidationError(name, f"an index into {here}, which has {len(node)} "
                                      "items", Described(f"{path!r} (index {token})"))
        else:
            if not isinstance(node, dict):
                raise ValidationError(name, f"a key path whose {here} is a table (to read "
                                      f"key {token!r})", Described(f"{path!r}: {here} is "
                                      f"{_kind(node)}"))
            if not last and token not in node:
                node[token] = [] if isinstance(tokens[depth + 1], int) else {}
        if last:
            node[token] = value
        else:
            node = node[token]


def _kind(value: Any) -> str:
    if isinstance(value, dict):
        return "a table"
    if isinstance(value, list):
        return f"an array of {len(value)} items"
    return f"a value ({value!r})"
