"""Progress of a campaign on the terminal: runs done, failed, rate and time left (tqdm).

>>> bar = RunProgress(200, "sweep")       # doctest: +SKIP
>>> bar(True); bar(False); bar.close()    # doctest: +SKIP
sweep:   1%|          | 2/200 [00:01<01:39, 2.0 run/s, failed=1]
"""

from __future__ import annotations

import sys
from typing import IO

__all__ = ["RunProgress"]


class RunProgress:
    """A progress bar over ``total`` runs; call it with ``ok`` once per finished run.

    Parameters
    ----------
    total
        Number of runs to do.
    label
        Shown before the bar.
    stream
        Where to write (default ``sys.stderr``).
    enabled
        False: do nothing (``--no-progress``, or nothing to do).
    """

    def __init__(self, total: int, label: str = "runs", stream: IO[str] | None = None,
                 enabled: bool = True):
        self.total = total
        self.done = 0
        self.failed = 0
        self._bar = None
        if enabled and total > 0:
            from tqdm import tqdm

            self._bar = tqdm(total=total, desc=label, unit="run", file=stream or sys.stderr,
                             dynamic_ncols=True, mininterval=0.5, smoothing=0.1,
                             postfix={"failed": 0})

    def __call__(self, ok: bool = True) -> None:
        """Count one finished run (``ok`` false: it failed)."""
        self.done += 1
        self.failed += not ok
        if self._bar is not None:
            if not ok:
                self._bar.set_postfix(failed=self.failed, refresh=False)
            self._bar.update(1)

    def close(self) -> None:
        """Finish the bar (leaves its last state on the terminal)."""
        if self._bar is not None:
            self._bar.close()
            self._bar = None

    def __enter__(self) -> RunProgress:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
