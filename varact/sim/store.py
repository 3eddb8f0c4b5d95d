"""A tidy result store: one row per run of a sweep, in one Parquet file, never half-written.

Columns: ``key`` (hash of the run's resolved scenario), ``run`` (index in the sweep),
``scenario``, ``allocator``, one column per swept key path (named by it, e.g.
``efficiency[0].time``), ``status`` (``"ok"``, ``"failed"``: the run raised, ``"lost"``: the
worker processes running it died on every attempt), ``error`` (text), ``wall_time`` [s] and
one column per kept metric (numbers as float64, booleans as 0 / 1, "not applicable" as NaN;
``stopped`` as text).

The file is rewritten whole and atomically (temporary file, then rename): a reader, or a
campaign killed at any moment, sees the previous complete file or the new one. Rows are
written as runs finish; to keep the rewriting cheap on big stores, a write waits until the
time since the previous one is at least :attr:`ResultStore.patience` times what that write
took (so writing costs at most ~1/patience of the campaign), and :meth:`ResultStore.flush`
writes whatever is pending (the sweep runner calls it when it stops, also on Ctrl-C).

>>> frame = load_store("varact-runs/crab3-fault-time/runs.parquet")  # doctest: +SKIP
"""

from __future__ import annotations

import json
import os
import time
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

import pandas as pd

from varact.errors import ValidationError

try:
    import pyarrow as pa
    import pyarrow.parquet as pq
except ImportError as error:  # pragma: no cover - pyarrow is in the sweep and test extras
    raise ImportError("the sweep result store needs pyarrow, which is not installed: "
                      "pip install 'varact[sweep]'") from error
from varact.sim.output import atomic_write

__all__ = ["STATUSES", "ResultStore", "column_type", "load_store", "store_schema"]

#: the values of the ``status`` column
STATUSES = ("ok", "failed", "lost")

_FIXED = [("key", pa.string()), ("run", pa.int64()), ("scenario", pa.string()),
          ("allocator", pa.string())]
_OUTCOME = [("status", pa.string()), ("error", pa.string()), ("wall_time", pa.float64())]


def column_type(values: Iterable[Any]) -> pa.DataType:
    """Arrow type of a parameter column from its possible values (empty: a float range)."""
    values = list(values)
    if not values or all(isinstance(v, (int, float)) and not isinstance(v, bool)
                         for v in values):
        if values and all(isinstance(v, int) for v in values):
            return pa.int64()
        return pa.float64()
    if all(isinstance(v, bool) for v in values):
        return pa.bool_()
    if all(isinstance(v, str) for v in values):
        return pa.string()
    return pa.string()  # arrays, tables, mixed: stored as JSON text


def store_schema(parameters: Mapping[str, pa.DataType], metrics: Iterable[str],
                 text_metrics: Iterable[str] = ()) -> pa.Schema:
    """Schema of a store: fixed columns, parameters (name -> type), outcome, metrics."""
    text = set(text_metrics)
    return pa.schema(_FIXED + list(parameters.items()) + _OUTCOME
                     + [(m, pa.string() if m in text else pa.float64()) for m in metrics])


def _cell(value: Any, kind: pa.DataType) -> Any:
    if value is None:
        return None
    if pa.types.is_string(kind) and not isinstance(value, str):
        return json.dumps(value, sort_keys=True)
    if pa.types.is_floating(kind):
        return float(value)
    return value


class ResultStore:
    """Rows of a sweep in a Parquet file at ``path``, appended as runs finish.

    Parameters
    ----------
    path
        The Parquet file (its folder is created).
    schema
        The columns (:func:`store_schema`). An existing file must have the same columns.
    patience
        A write waits until the time since the previous one is ``patience`` times what that
        write took (0: write at every row).

    Raises
    ------
    ValidationError
        Naming ``store`` when the existing file has other columns (another sweep's store).
    """

    def __init__(self, path: str | os.PathLike, schema: pa.Schema, patience: float = 50.0):
        self.path = Path(path)
        self.schema = schema
        self.patience = float(patience)
        self._tables: list[pa.Table] = []
        self._pending: list[dict[str, Any]] = []
        self._last_write = 0.0
        self._write_cost = 0.0
        if self.path.exists():
            existing = pq.read_table(self.path)
            if not existing.schema.equals(schema, check_metadata=False):
                raise ValidationError(
                    "store", f"a store of this sweep's columns ({', '.join(schema.names)})",
                    f"{self.path} with columns {', '.join(existing.schema.names)}",
                    "Use another output folder, or --force to start this store afresh.")
            self._tables.append(existing)

    @property
    def keys(self) -> set[str]:
        """Keys of the stored runs (written or pending)."""
        keys = {row["key"] for row in self._pending}
        for table in self._tables:
            keys.update(table.column("key").to_pylist())
        return keys

    def statuses(self) -> dict[str, str]:
        """Key -> status of every stored run."""
        found: dict[str, str] = {}
        for table in self._tables:
            found.update(zip(table.column("key").to_pylist(),
                             table.column("status").to_pylist(), strict=True))
        found.update({row["key"]: row["status"] for row in self._pending})
        return found

    def __len__(self) -> int:
        return sum(table.num_rows for table in self._tables) + len(self._pending)

    def add(self, row: Mapping[str, Any]) -> None:
        """Add one run's row (column -> value; missing columns are null); maybe write."""
        self._pending.append({name: _cell(row.get(name), self.schema.field(name).type)
                              for name in self.schema.names})
        if time.perf_counter() - self._last_write >= self.patience * self._write_cost:
            self.flush()

    def discard(self, keys: Iterable[str]) -> None:
        """Drop the stored rows of ``keys`` (to run them again); written at the next flush."""
        drop = set(keys)
        if not drop:
            return
        self.flush()
        table = self._table()
        mask = pa.array([key not in drop for key in table.column("key").to_pylist()])
        self._tables = [table.filter(mask)]
        self._write()

    def _table(self) -> pa.Table:
        if self._pending:
            self._tables.append(pa.Table.from_pylist(self._pending, schema=self.schema))
            self._pending = []
        if not self._tables:
            return self.schema.empty_table()
        if len(self._tables) > 1:
            self._tables = [pa.concat_tables(self._tables)]
        return self._tables[0]

    def _write(self) -> None:
        started = time.perf_counter()
        table = self._table()
        atomic_write(self.path, lambda temporary: pq.write_table(table, temporary))
        self._last_write = time.perf_counter()
        self._write_cost = self._last_write - started

    def flush(self) -> None:
        """Write every pending row now (atomically)."""
        if self._pending or not self.path.exists():
            self._write()

    def frame(self) -> pd.DataFrame:
        """The stored rows as a DataFrame (pending rows included)."""
        return self._table().to_pandas()


def load_store(path: str | os.PathLike) -> pd.DataFrame:
    """Load a result store as a DataFrame, one row per run.

    Raises
    ------
    ValidationError
        Naming ``path`` when there is no such file.
    """
    path = Path(path)
    if path.is_dir() and (path / "runs.parquet").is_file():
        path = path / "runs.parquet"
    if not path.is_file():
        raise ValidationError("path", "a result store (a sweep's runs.parquet, or its folder)",
                              str(path))
    return pd.read_parquet(path)
