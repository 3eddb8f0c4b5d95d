"""Atomic file writing: a temporary file in the target directory, then ``os.replace``."""

from __future__ import annotations

import contextlib
import os
import tempfile
from collections.abc import Callable
from pathlib import Path

__all__ = ["atomic_write"]

#: permissions of a written file (mkstemp creates 0600 files)
_MODE = 0o644


def atomic_write(target: str | os.PathLike[str], write: Callable[[str], None]) -> Path:
    """Write ``target`` atomically: ``write(temporary_path)``, then rename over ``target``.

    The temporary file lives in the target's directory (so the rename is atomic on one
    file system), is hidden (leading dot) and keeps the target's extension (writers that pick
    the format from it still work). If ``write`` raises (or is interrupted), the temporary file
    is removed, ``target`` is left as it was, and the exception propagates.

    Returns
    -------
    pathlib.Path
        ``target``.
    """
    path = Path(target)
    descriptor, temporary = tempfile.mkstemp(dir=path.parent or ".", prefix=f".{path.name}.",
                                             suffix=f".tmp{path.suffix}")
    os.close(descriptor)
    try:
        write(temporary)
        os.chmod(temporary, _MODE)
        os.replace(temporary, path)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(temporary)
        raise
    return path
