"""Atomic writing of run outputs: a file, and a run's folder, is either complete or absent.

Each file is written to a hidden temporary beside it and renamed into place. A run's whole
folder is written the same way (:class:`RunFolder`): its files go into a hidden temporary
folder beside the target, renamed into place when every file is written, so a run killed
half-way leaves no incomplete set of files under the target's name. Temporary folders of
runs that died are removed when the next run starts in the same place.
"""

from __future__ import annotations

import contextlib
import ctypes
import ctypes.util
import errno
import json
import math
import os
import re
import shutil
import tempfile
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import IO, Any

import numpy as np
import pandas as pd

from varact.errors import Described, ValidationError

__all__ = [
    "RunFolder",
    "atomic_open",
    "atomic_write",
    "clean_stale_temporaries",
    "json_ready",
    "write_csv",
    "write_json",
    "write_text",
]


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


# -- whole folders -------------------------------------------------------------------------

#: marker in the names of temporary run folders: ``.<name>.partial-<pid>-<random>``
_PARTIAL = ".partial-"
#: names of the temporaries of :func:`atomic_write` / :func:`atomic_open`
_FILE_TEMPORARY = re.compile(r"\..+\.[a-z0-9_]{8}\.tmp(\.[^.]+)?")


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # another user's live process
        return True
    return True


def clean_stale_temporaries(folder: Path) -> list[Path]:
    """Remove what killed writers left in ``folder``.

    That is: temporary run folders (``.<name>.partial-<pid>-*``) of processes that are no
    longer alive, and hidden temporaries of interrupted atomic writes
    (``.<name>.<8 random>.tmp<suffix>``) older than a minute. Returns the removed paths.
    """
    removed: list[Path] = []
    if not folder.is_dir():
        return removed
    for entry in folder.iterdir():
        name = entry.name
        if not name.startswith("."):
            continue
        if _PARTIAL in name and entry.is_dir():
            try:
                pid = int(name.rsplit(_PARTIAL, 1)[1].split("-", 1)[0])
            except ValueError:
                continue
            if not _alive(pid):
                shutil.rmtree(entry, ignore_errors=True)
                removed.append(entry)
        elif _FILE_TEMPORARY.fullmatch(name) and entry.is_file():
            # an atomic write's temporary: .<target>.<random>.tmp<suffix>; the write would
            # have removed it unless its process was killed, and a live write renames it
            # within milliseconds, so only old ones are removed
            with contextlib.suppress(OSError):
                if _age(entry) > 60.0:
                    entry.unlink()
                    removed.append(entry)
    return removed


def _age(path: Path) -> float:
    return time.time() - path.stat().st_mtime


def _exchange(first: Path, second: Path) -> bool:
    """Swap two paths atomically (Linux ``renameat2(RENAME_EXCHANGE)``); False if unavailable."""
    name = ctypes.util.find_library("c")
    if name is None:
        return False
    try:
        libc = ctypes.CDLL(name, use_errno=True)
        renameat2 = libc.renameat2
    except (OSError, AttributeError):
        return False
    at_fdcwd, rename_exchange = -100, 2
    result = renameat2(at_fdcwd, os.fsencode(first), at_fdcwd, os.fsencode(second),
                       rename_exchange)
    if result != 0:
        code = ctypes.get_errno()
        if code in (errno.ENOSYS, errno.EINVAL, errno.ENOTSUP):
            return False
        raise OSError(code, os.strerror(code), str(first))
    return True


class RunFolder:
    """A run's output folder, written whole or not at all.

    Checked at construction, before anything is simulated: ``target`` must be a new folder,
    an empty one, or (with ``replace``) an existing one, and its parent must be writable
    (the temporary folder is created there at once). Write the files into :attr:`path`;
    :meth:`commit` renames it into place (replacing the old folder atomically where the
    system allows, else by two renames), :meth:`discard` removes it. As a context manager it
    commits on success and discards on an exception.

    Parameters
    ----------
    target
        The output folder.
    replace
        Replace a non-empty ``target`` (default: refuse it, so that the files of an earlier
        run never mix with this one's).
    option
        How the folder was given, for messages (e.g. ``"--out"``).

    Raises
    ------
    ValidationError
        Naming ``option`` when ``target`` is a file, a non-empty folder without ``replace``,
        or cannot be created.
    """

    def __init__(self, target: str | os.PathLike, *, replace: bool = False,
                 option: str = "out"):
        self.target = Path(target)
        self.option = option
        if self.target.exists() or self.target.is_symlink():
            if not self.target.is_dir():
                raise ValidationError(option, "a folder (new, empty, or replaced with --force)",
                                      Described(f"{self.target}, which is a file"))
            entries = [e.name for e in self.target.iterdir()]
            if entries and not replace:
                raise ValidationError(
                    option, "a new or empty folder", Described(
                        f"{self.target}, which holds {len(entries)} entries "
                        f"({', '.join(sorted(entries)[:3])}{', ...' if len(entries) > 3 else ''})"),
                    "Its files would mix with this run's: choose another folder, or pass "
                    "--force to replace it.")
        parent = self.target.parent
        try:
            parent.mkdir(parents=True, exist_ok=True)
            clean_stale_temporaries(parent)
            self.path = Path(tempfile.mkdtemp(
                dir=parent, prefix=f".{self.target.name}{_PARTIAL}{os.getpid()}-"))
        except OSError as error:
            raise ValidationError(option, "a folder varact can create and write",
                                  Described(str(self.target)),
                                  f"{error.strerror or error}.") from None
        self.committed = False

    def commit(self) -> Path:
        """Move the written folder into place; return the target."""
        os.chmod(self.path, 0o755)
        target = self.target
        if target.is_dir() and any(target.iterdir()):
            if not _exchange(self.path, target):
                old = Path(tempfile.mkdtemp(dir=target.parent,
                                            prefix=f".{target.name}{_PARTIAL}{os.getpid()}-"))
                os.rename(target, old / "old")
                os.rename(self.path, target)
                self.path = old
            shutil.rmtree(self.path, ignore_errors=True)  # now the old contents
        else:
            os.replace(self.path, target)  # onto nothing, or onto an empty folder
        self.committed = True
        return target

    def discard(self) -> None:
        """Remove the temporary folder and what was written into it."""
        if not self.committed:
            shutil.rmtree(self.path, ignore_errors=True)

    def __enter__(self) -> Path:
        return self.path

    def __exit__(self, kind, value, traceback) -> None:
        if kind is None:
            self.commit()
        else:
            self.discard()
