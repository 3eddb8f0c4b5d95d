"""Atomic writing of run outputs: a file is either complete or absent, never half-written."""

from __future__ import annotations

import contextlib
import json
import math
import os
import tempfile
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import IO, Any

import numpy as np
import pandas as pd

__all__ = ["atomic_open", "atomic_write", "json_ready", "write_csv", "write_json", "write_text"]


#: permissions of a written file (mkstemp creates 0600 files)
_MODE = 0o644


def _temporary_beside(target: Path) -> str:
    """Create a hidden temporary file in ``target``'s folder, keeping its extension."""
    target.parent.mkdir(parents=True, exist_ok=True)
    descriptor, temporary = tempfile.mkstemp(dir=target.parent, prefix=f".{target.name}.",
                                             suffix=f".tmp{target.suffix}")
    os.close(descriptor)
    return temporary


def atomic_write(path: str | os.PathLike, writer: Callable[[str], None]) -> Path:
    """Write ``path`` atomically: ``writer(temporary_path)``, then rename over ``path``.

    The temporary file lives in the target's folder (so the rename is atomic on one file
    system), is hidden and keeps the target's extension (writers that pick the format from it
    still work). If ``writer`` raises or is interrupted, the temporary file is removed, ``path``
    is left as it was, and the exception propagates.
    """
    target = Path(path)
    temporary = _temporary_beside(target)
    try:
        writer(temporary)
        os.chmod(temporary, _MODE)
        os.replace(temporary, target)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(temporary)
        raise
    return target


@contextlib.contextmanager
def atomic_open(path: str | os.PathLike, mode: str = "w", **kwargs: Any) -> Iterator[IO]:
    """Open a temporary file beside ``path``; on success it replaces ``path`` atomically.

    If the block raises (or the process is interrupted), the temporary file is removed and
    ``path`` is left as it was.
    """
    target = Path(path)
    temporary = _temporary_beside(target)
    try:
        with open(temporary, mode, **kwargs) as stream:
            yield stream
            stream.flush()
            os.fsync(stream.fileno())
        os.chmod(temporary, _MODE)
        os.replace(temporary, target)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(temporary)
        raise


def json_ready(value: Any) -> Any:
    """Convert numpy scalars/arrays and non-finite floats into plain JSON values (NaN -> None)."""
    if isinstance(value, dict):
        return {str(k): json_ready(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [json_ready(v) for v in value]
    if isinstance(value, np.ndarray):
        return [json_ready(v) for v in value.tolist()]
    if isinstance(value, (np.bool_, bool)):
        return bool(value)
    if isinstance(value, (np.integer,)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        number = float(value)
        return number if math.isfinite(number) else None
    return value


def write_json(path: str | os.PathLike, data: Any) -> Path:
    """Write ``data`` as indented JSON, atomically."""
    with atomic_open(path, "w", encoding="utf-8") as stream:
        json.dump(json_ready(data), stream, indent=2, sort_keys=False)
        stream.write("\n")
    return Path(path)


def write_text(path: str | os.PathLike, text: str) -> Path:
    """Write ``text``, atomically."""
    with atomic_open(path, "w", encoding="utf-8") as stream:
        stream.write(text)
    return Path(path)


def write_csv(path: str | os.PathLike, frame: pd.DataFrame) -> Path:
    """Write a DataFrame as CSV (no index), atomically."""
    with atomic_open(path, "w", encoding="utf-8", newline="") as stream:
        frame.to_csv(stream, index=False)
    return Path(path)
