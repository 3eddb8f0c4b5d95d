"""Running sweeps: same rows whatever executes them, resume, failures kept, lost workers."""

from __future__ import annotations

import os
import signal
import time
from pathlib import Path

import pandas as pd
import pyarrow.parquet as pq
import pytest

from varact.errors import ValidationError
from varact.sim import sweep_runner
from varact.sim.campaign import parallel_map
from varact.sim.executors import MAX_BATCH, batch_sizes, run_unordered
from varact.sim.store import ResultStore, load_store, store_schema
from varact.sim.sweep import execute_run, load_sweep, resolve_runs
from varact.sim.sweep_runner import run_sweep, sweep_schema


def _store(tmp_path: Path, name: str) -> Path:
    return tmp_path / name / "runs.parquet"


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
            # at a run's end (not after a guessed delay), kill a worker that is running one
            busy = {address: tasks for address, tasks in client.processing().items()
                    if tasks and address in pids}
            if killed or not busy:
                return
            address = next(iter(busy))
            killed.update(address=address, tasks=len(busy[address]))
            os.kill(pids[address], signal.SIGKILL)  # as a pre-empted node would
        return tick

    outcome = run_sweep(sweep, _store(tmp_path, "killed"), scheduler=client, progress=progress)
    assert killed and killed["tasks"] >= 1  # the killed worker was running runs
    assert outcome.ran == 12 and outcome.failed == 0
    serial = run_sweep(sweep, _store(tmp_path, "serial"))
    assert comparable(load_store(_store(tmp_path, "killed"))) == comparable(serial.frame)


@pytest.mark.slow
def test_a_run_that_kills_every_dask_worker_is_stored_lost_and_the_others_finish(
        write_sweep, tmp_path, comparable, dask_client, monkeypatch):
    sweep = load_sweep(write_sweep())
    runs = resolve_runs(sweep)
    poison = runs[3].key

    def dies_on_one_run(run):  # a closure: sent to the workers by value
        if run.key == poison:
            os._exit(3)  # as a segfault or an out-of-memory kill would, on every attempt
        return execute_run(run)

    monkeypatch.setattr(sweep_runner, "execute_run", dies_on_one_run)
    client = dask_client
    client.wait_for_workers(2)
    # 2 runs per task: the task holding the poison run is lost with its neighbour; the two
    # are run again one at a time, and only the poison run is given up
    outcome = run_sweep(sweep, _store(tmp_path, "poison"), scheduler=client, batch=2)
    assert (outcome.ran, outcome.failed) == (8, 1)
    frame = load_store(_store(tmp_path, "poison")).set_index("key")
    lost = frame.loc[poison]
    assert lost["status"] == "lost"
    assert lost["error"] == ("KilledWorker: the 2 workers that ran it all died "
                             "(distributed.scheduler.allowed-failures = 1); the other runs "
                             "went on")
    assert pd.isna(lost["energy"]) and pd.isna(lost["wall_time"])
    others = frame.drop(index=poison).reset_index()
    assert set(others["status"]) == {"ok"}
    monkeypatch.undo()
    serial = run_sweep(sweep, _store(tmp_path, "serial")).frame
    assert comparable(others) == comparable(serial[serial["key"] != poison])
    # the same command with --retry-failed runs it again (and loses it again)
    monkeypatch.setattr(sweep_runner, "execute_run", dies_on_one_run)
    again = run_sweep(sweep, _store(tmp_path, "poison"), scheduler=client, retry_failed=True)
    assert (again.skipped, again.ran, again.failed) == (7, 1, 1)


def _wait_for_gate(item: tuple[str, str]) -> str:
    """``_gate_items(gate)(name)`` for ``item = (name, gate)``, as a module-level function (what
    a local process pool can send to its workers)."""
    name, gate = item
    return _gate_items(gate)(name)


def test_local_results_are_reported_as_they_finish_not_in_order(tmp_path):
    # the first item finishes only after on_result has seen the second one
    gate = str(tmp_path / "gate")
    seen: list[str] = []

    def on_result(result: str) -> None:
        seen.append(result)
        Path(gate).touch()

    results = parallel_map(_wait_for_gate, [("gated", gate), ("fast", gate)], workers=2,
                           on_result=on_result)
    assert results == ["released", "fast"]
    assert seen == ["fast", "released"]


def _gate_items(gate: str):
    """A function for two items: "fast" returns at once, "gated" waits until ``gate`` exists
    (at most 20 s) and says whether it was let through."""
    def run(item: str) -> str:
        if item == "fast":
            return "fast"
        deadline = time.monotonic() + 20.0
        while not os.path.exists(gate):
            if time.monotonic() > deadline:
                return "never released"
            time.sleep(0.005)
        return "released"
    return run


def test_dask_results_are_reported_as_they_finish_not_at_the_end(tmp_path, dask_client):
    # the second item finishes only after on_result has seen the first one: with results
    # reported at the end (gather), it would wait in vain
    gate = tmp_path / "gate"
    seen: list[str] = []

    def on_result(result: str) -> None:
        seen.append(result)
        gate.touch()

    results = parallel_map(_gate_items(str(gate)), ["fast", "gated"], scheduler=dask_client,
                           on_result=on_result)
    assert results == ["fast", "released"]
    assert seen == ["fast", "released"]


@pytest.mark.parametrize("count", [1, 3, 8, 12, 200, 1001])
@pytest.mark.parametrize("threads", [1, 2, 16])
def test_guided_batches_cover_every_item_and_shrink_to_single_items(count, threads):
    sizes = batch_sizes(count, threads)
    assert sum(sizes) == count and min(sizes) >= 1 and max(sizes) <= MAX_BATCH
    assert sizes == sorted(sizes, reverse=True)  # large first, single items last
    assert sizes[-1] == 1
    # no task holds more than its share of what was left when it was sent
    left = count
    for size in sizes:
        assert size == 1 or size <= left / (2 * threads)
        left -= size
    assert batch_sizes(count, threads, batch=3) == [3] * (count // 3) + [count % 3] * (
        count % 3 > 0)
