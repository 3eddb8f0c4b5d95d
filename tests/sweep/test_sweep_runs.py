"""Running sweeps: same rows whatever executes them, resume, failures kept, lost workers."""

from __future__ import annotations

import os
import signal
from pathlib import Path

import pandas as pd
import pyarrow.parquet as pq
import pytest

from varact.errors import ValidationError
from varact.sim.executors import run_unordered
from varact.sim.store import ResultStore, load_store, store_schema
from varact.sim.sweep import load_sweep, resolve_runs
from varact.sim.sweep_runner import run_sweep, sweep_schema


def _store(tmp_path: Path, name: str) -> Path:
    return tmp_path / name / "runs.parquet"


@pytest.fixture(scope="module")
def dask_client():
    """A client of a LocalCluster of 2 single-threaded worker processes (shared: it is slow
    to start and its workers import varact on their first run)."""
    distributed = pytest.importorskip("dask.distributed")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster, \
            distributed.Client(cluster) as client:
        yield client


def test_serial_processes_and_dask_store_the_same_rows(write_sweep, tmp_path, comparable,
                                                       dask_client):
    sweep = load_sweep(write_sweep())
    serial = run_sweep(sweep, _store(tmp_path, "serial"))
    processes = run_sweep(sweep, _store(tmp_path, "processes"), workers=2)
    dask = run_sweep(sweep, _store(tmp_path, "dask"), scheduler=dask_client)
    batched = run_sweep(sweep, _store(tmp_path, "batched"), scheduler=dask_client, batch=3)
    assert serial.total == serial.ran == 8 and serial.failed == 0
    rows = comparable(serial.frame)
    assert {row["status"] for row in rows} == {"ok"}
    assert comparable(processes.frame) == rows
    assert comparable(dask.frame) == rows
    assert comparable(batched.frame) == rows  # 3 + 3 + 2 runs per task
    # what is on disk is what was returned, and it loads in one call
    assert comparable(load_store(_store(tmp_path, "dask").parent)) == rows
    # the runs differ from each other (the swept values matter)
    assert len({row["energy"] for row in rows}) == len(rows)


def test_a_stopped_campaign_keeps_its_runs_and_the_same_command_finishes_it(
        write_sweep, tmp_path, comparable):
    sweep = load_sweep(write_sweep())
    store = _store(tmp_path, "resume")
    done: list[bool] = []

    def progress(total):
        assert total == 8
        def tick(ok):
            done.append(ok)
            if len(done) == 3:
                raise KeyboardInterrupt  # Ctrl-C after three runs
        return tick

    with pytest.raises(KeyboardInterrupt):
        run_sweep(sweep, store, progress=progress)
    kept = load_store(store)
    assert len(kept) == 3 and set(kept["status"]) == {"ok"}
    totals: list[int] = []
    again = run_sweep(sweep, store, progress=lambda total: totals.append(total) or bool)
    assert (again.skipped, again.ran, totals) == (3, 5, [5])
    fresh = run_sweep(sweep, _store(tmp_path, "fresh"))
    assert comparable(load_store(store)) == comparable(fresh.frame)
    # a third time there is nothing left to run
    assert run_sweep(sweep, store).ran == 0


FAILING = """
[sweep]
metrics = ["y1_max", "stopped"]
[[sweep.parameters]]
key = "path.at_end"
values = ["stop", "error", "hold"]
"""
SHORT_LINE = """
[scenario]
name = "short-line"
duration = 4.0
control_rate = 20.0
[vehicle]
preset = "crab3"
[path]
type = "line"
start = [0.0, 0.0]
end = [2.0, 0.0]
[initial]
state = [0.0, -0.5, 0.0, 0.0, 0.0, 0.0]
"""


@pytest.mark.parametrize("workers", [1, 2])
def test_a_run_that_raises_is_stored_with_its_error_and_the_others_complete(
        write_sweep, tmp_path, workers):
    # a 2 m line at 1 m/s for 4 s: with at_end = "error" the run raises PathEndReached
    sweep = load_sweep(write_sweep(FAILING, SHORT_LINE))
    outcome = run_sweep(sweep, _store(tmp_path, f"fail{workers}"), workers=workers)
    frame = outcome.frame.set_index("path.at_end")
    assert outcome.failed == 1 and outcome.ran == 3
    assert frame.loc["error", "status"] == "failed"
    assert "PathEndReached" in frame.loc["error", "error"]
    assert pd.isna(frame.loc["error", "y1_max"])
    assert list(frame.loc[["stop", "hold"], "status"]) == ["ok", "ok"]
    assert frame.loc["stop", "stopped"] == "path-end"
    assert pd.isna(frame.loc["stop", "error"])
    # a failed run counts as stored; --retry-failed runs it again (and it fails again)
    assert run_sweep(sweep, _store(tmp_path, f"fail{workers}")).ran == 0
    retried = run_sweep(sweep, _store(tmp_path, f"fail{workers}"), retry_failed=True)
    assert (retried.ran, retried.failed, len(retried.frame)) == (1, 1, 3)


def test_the_store_is_on_disk_after_every_run_and_rejects_another_sweeps_columns(tmp_path):
    path = tmp_path / "s.parquet"
    schema = store_schema({"guidance.speed": sweep_schema.__globals__["column_type"]([1.0])},
                          ["y1_max"])
    store = ResultStore(path, schema, patience=0.0)
    for i in range(3):
        store.add({"key": f"k{i}", "run": i, "status": "ok", "guidance.speed": 0.5 * i,
                   "y1_max": float(i)})
        assert pq.read_table(path).num_rows == i + 1
    assert not [p for p in tmp_path.iterdir() if p.name != "s.parquet"]  # no temporaries
    assert ResultStore(path, schema).keys == {"k0", "k1", "k2"}
    other = store_schema({"guidance.k_s": schema.field("guidance.speed").type}, ["y1_max"])
    with pytest.raises(ValidationError, match="^store"):
        ResultStore(path, other)
    with pytest.raises(ValidationError, match="^path"):
        load_store(tmp_path / "nothing-here")


def _dies_the_first_time(marker: str) -> int:
    if not os.path.exists(marker):
        Path(marker).touch()
        os._exit(3)  # the worker process dies (as on a segfault or an OOM kill)
    return os.getpid()


def test_a_local_worker_that_dies_has_its_items_run_again(tmp_path):
    marker = str(tmp_path / "died-once")
    results = list(run_unordered(_dies_the_first_time, [marker] * 4, workers=2))
    assert sorted(position for position, _, _ in results) == [0, 1, 2, 3]
    assert all(failure is None and isinstance(pid, int) for _, pid, failure in results)
    assert os.path.exists(marker)


KILL = """
[sweep]
metrics = ["y1_max", "energy"]
[[sweep.parameters]]
key = "initial.state[1]"
values = [-0.6, -0.4, -0.2, 0.2, 0.4, 0.6]
[[sweep.parameters]]
key = "allocation.allocator"
values = ["qp", "wls"]
"""


@pytest.mark.slow
def test_a_dask_worker_killed_mid_campaign_loses_nothing(write_sweep, tmp_path, comparable,
                                                         dask_client):
    client = dask_client
    sweep = load_sweep(write_sweep(KILL, SHORT_LINE.replace("4.0", "6.0").replace(
        "end = [2.0, 0.0]", "end = [30.0, 0.0]")))
    assert len(resolve_runs(sweep)) == 12
    killed: dict[str, object] = {}
    client.wait_for_workers(2)
    pids = client.run(os.getpid)

    def progress(total):
        def tick(ok):
            if killed:
                return
            busy = {address: tasks for address, tasks in client.processing().items() if tasks}
            address = next(iter(busy))
            killed.update(address=address, tasks=len(busy[address]))
            os.kill(pids[address], signal.SIGKILL)  # as a pre-empted node would
        return tick

    outcome = run_sweep(sweep, _store(tmp_path, "killed"), scheduler=client, progress=progress)
    assert killed and killed["tasks"] >= 1  # the killed worker was running runs
    assert outcome.ran == 12 and outcome.failed == 0
    serial = run_sweep(sweep, _store(tmp_path, "serial"))
    assert comparable(load_store(_store(tmp_path, "killed"))) == comparable(serial.frame)
