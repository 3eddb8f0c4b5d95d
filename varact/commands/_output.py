"""The output folder of a command: checked before anything runs, written whole or not at all."""

from __future__ import annotations

from pathlib import Path

from varact.sim.output import RunFolder

__all__ = ["output_folder"]


def output_folder(out: Path | None, default: Path, force: bool) -> RunFolder:
    """The :class:`~varact.sim.output.RunFolder` of ``--out`` (or of ``default``).

    A folder given with ``--out`` must be new or empty unless ``--force``; the default folder
    (varact's own, under ``./varact-runs``) is replaced on each run. Either way the new files
    replace the old ones as a whole, never mixed with them.

    Raises
    ------
    ValidationError
        Naming ``--out`` when the folder is a file, non-empty without ``--force``, or cannot
        be created or written.
    """
    if out is None:
        return RunFolder(default, replace=True, option="--out (default)")
    return RunFolder(out, replace=force, option="--out")
