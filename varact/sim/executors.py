"""Run a function over many items and hand back each result as soon as it is done.

Three executors, one interface (:func:`run_unordered`): serially in this process, in local
worker processes, or on a Dask cluster (an existing one at a scheduler address, or a
``LocalCluster`` started for the campaign). Results arrive in completion order as
``(position, result, failure)``; ``failure`` is text when the *infrastructure* lost the item
(the function itself is expected to record its own errors in its result).

Lost workers:

- local processes: when a worker process dies, the pool breaks; the items not finished are
  submitted again to a new pool, once; those lost a second time come back as failures.
- Dask: short items are grouped a few per task (``batch``). The scheduler re-runs the
  tasks of a worker that dies on another worker (up to
  ``distributed.scheduler.allowed-failures`` times, then the task fails with
  ``KilledWorker``). The items of a batch that failed so are submitted again one per task
  (once), so an item that kills every worker running it is lost alone: it comes back as a
  failure naming the number of workers it took down, and the other items finish.

Dask overhead. On a machine whose cores all run workers, whatever else a Dask process does
is taken from the runs. A worker's event loop by default samples the running task's stack
every 10 ms (its statistical profiler, which walks the whole Python stack of a run), checks
its own latency every 20 ms and polls its memory every 100 ms; this costs ~5 % of a core
per worker. A ``LocalCluster`` started here turns the profiler off and slows these polls
(:data:`LOCAL_CLUSTER_CONFIG`); the workers of an existing cluster keep their own settings
(``docs/sweeps.md`` shows how to set the same ones there).
"""

from __future__ import annotations

import contextlib
import itertools
from collections import deque
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from typing import Any, TypeVar

from varact.errors import ValidationError

__all__ = ["EXECUTORS", "LOCAL_CLUSTER_CONFIG", "batch_sizes", "check_executor",
           "dask_client", "dask_outcomes", "run_unordered"]

_T = TypeVar("_T")

#: the executors :func:`run_unordered` can use
EXECUTORS = ("serial", "processes", "dask")

#: how many times the local pool is rebuilt after a worker process died
POOL_RETRIES = 1
#: Dask: at most this many items per task ...
MAX_BATCH = 8
#: ... and a task takes at most 1 / (this x worker threads) of the items not yet sent, so
#: the tasks shrink towards the end and the workers finish together
TAIL_SHARE = 2

#: Dask settings of a ``LocalCluster`` started by :func:`dask_client` (its workers inherit
#: them): no statistical profiler, and the event-loop latency check, the system monitor and
#: the memory monitor polled seldom (their defaults cost each worker ~5 % of a core, taken
#: from the runs when every core runs a worker). ``worker-saturation = 1`` hands a
#: single-threaded worker one task at a time (of a campaign of more than two tasks per
#: thread): when a worker dies, the scheduler counts the death against every task it held
#: (one step towards ``allowed-failures``), so it must hold only the one it was running.
LOCAL_CLUSTER_CONFIG: dict[str, Any] = {
    "distributed.scheduler.worker-saturation": 1.0,
    "distributed.worker.profile.enabled": False,
    "distributed.admin.tick.interval": "1s",
    "distributed.admin.system-monitor.interval": "2s",
    "distributed.worker.memory.monitor-interval": "1s",
}


def _positive_int(name: str, value: Any) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or value < 1:
        raise ValidationError(name, "a positive integer", value)
    return value


def check_executor(workers: int = 1, scheduler: Any = None,
                   local_cluster: int | None = None) -> str:
    """Which executor the options select; raise naming the option on a bad combination."""
    _positive_int("workers", workers)
    if local_cluster is not None:
        _positive_int("local_cluster", local_cluster)
    if scheduler is not None and local_cluster is not None:
        raise ValidationError("scheduler", "either a scheduler address or a local cluster, "
                              "not both", scheduler)
    if (scheduler is not None or local_cluster is not None) and workers != 1:
        raise ValidationError("workers", "1 with a Dask cluster (it has its own workers)",
                              workers)
    if scheduler is not None and not (hasattr(scheduler, "submit")
                                      or isinstance(scheduler, str) and scheduler):
        raise ValidationError("scheduler", "a Dask scheduler address (e.g. "
                              "'tcp://127.0.0.1:8786') or a dask.distributed.Client", scheduler)
    if scheduler is not None or local_cluster is not None:
        return "dask"
    return "processes" if workers > 1 else "serial"


@contextlib.contextmanager
def dask_client(scheduler: Any = None, local_cluster: int | None = None) -> Iterator[Any]:
    """A Dask client for ``scheduler`` (a Client, or an address), or for a new cluster.

    With ``local_cluster``, a ``LocalCluster`` of that many single-threaded worker processes
    is started with :data:`LOCAL_CLUSTER_CONFIG`, and closed on exit.
    """
    if scheduler is not None and hasattr(scheduler, "submit"):
        yield scheduler
        return
    try:
        from dask.distributed import Client, LocalCluster
    except ImportError as error:
        raise ImportError("running on a Dask cluster needs dask.distributed, which is not "
                          "installed: pip install 'varact[dask]'") from error
    if scheduler is not None:
        with Client(scheduler) as client:
            yield client
        return
    import dask

    with dask.config.set(LOCAL_CLUSTER_CONFIG), \
            LocalCluster(n_workers=local_cluster, threads_per_worker=1, processes=True,
                         dashboard_address=None) as cluster, Client(cluster) as client:
        yield client


def _serial(function: Callable[[_T], Any], items: Sequence[_T]
            ) -> Iterator[tuple[int, Any, str | None]]:
    for position, item in enumerate(items):
        yield position, function(item), None


def _processes(function: Callable[[_T], Any], items: Sequence[_T], workers: int
               ) -> Iterator[tuple[int, Any, str | None]]:
    pending = dict(enumerate(items))
    for _ in range(1 + POOL_RETRIES):
        with ProcessPoolExecutor(max_workers=min(workers, len(pending))) as pool:
            futures = {pool.submit(function, item): position
                       for position, item in pending.items()}
            try:
                while futures:
                    done, _ = wait(futures, return_when=FIRST_COMPLETED)
                    for future in done:
                        position = futures.pop(future)
                        try:
                            result = future.result()
                        except BrokenProcessPool:
                            continue  # stays pending: retried in a new pool
                        except Exception as error:  # noqa: BLE001 - e.g. unpicklable result
                            pending.pop(position)
                            yield position, None, f"{type(error).__name__}: {error}"
                            continue
                        pending.pop(position)
                        yield position, result, None
            finally:
                for future in futures:
                    future.cancel()
        if not pending:
            return
    for position in list(pending):
        yield position, None, "the worker process running it died (twice)"


def _run_batch(task: tuple[Callable[[_T], Any], Sequence[_T]]) -> list[Any]:
    function, items = task
    return [function(item) for item in items]


def batch_sizes(count: int, threads: int, batch: int | None = None) -> list[int]:
    """Items per Dask task, in submission order, for ``count`` items on ``threads`` threads.

    A fixed ``batch``; by default guided: each task takes ``remaining // (TAIL_SHARE x
    threads)`` items, between 1 and :data:`MAX_BATCH`. Few tasks while much is left (each
    task costs the scheduler and a worker a few ms), single items at the end (no worker
    waits long for the last).
    """
    if batch is not None:
        return [batch] * (count // batch) + ([count % batch] if count % batch else [])
    sizes = []
    while count > 0:
        size = max(1, min(MAX_BATCH, count // (TAIL_SHARE * threads)))
        sizes.append(size)
        count -= size
    return sizes


def _killed_text(error: BaseException) -> str:
    deaths = getattr(error, "allowed_failures", None)
    told = "every worker that ran it died" if deaths is None else (
        f"the {deaths + 1} workers that ran it all died "
        f"(distributed.scheduler.allowed-failures = {deaths})")
    return f"KilledWorker: {told}; the other runs went on"


def dask_outcomes(function: Callable[[_T], Any], items: Sequence[_T], client: Any,
                  batch: int | None = None) -> Iterator[tuple[int, Any, str | None, int]]:
    """Run ``items`` on the cluster of ``client``; yield results as their tasks finish.

    Yields ``(position, result or None, failure text or None, attempts)``. ``attempts`` is
    how many workers died under the item (+1), as far as the client knows: 1 for an item
    whose task finished, more for an item lost with ``KilledWorker``.

    The items of a batch lost with ``KilledWorker`` are run again one at a time, each alone
    in its task (the scheduler counts a death against every task waiting on the worker, so
    two suspects side by side could take each other down).
    """
    from dask.distributed import as_completed

    threads = sum(client.nthreads().values()) or 1
    members: dict[Any, list[int]] = {}
    suspects: deque[int] = deque()
    suspect_keys: set[Any] = set()

    def submit(groups: Sequence[Sequence[int]]) -> list[Any]:
        futures = client.map(_run_batch, [(function, [items[i] for i in group])
                                          for group in groups], pure=False)
        for future, group in zip(futures, groups, strict=True):
            members[future.key] = list(group)
        return futures

    def next_suspect() -> None:
        if suspects and not suspect_keys:
            (future,) = submit([[suspects.popleft()]])
            suspect_keys.add(future.key)
            remaining.add(future)
            completed.add(future)

    starts = list(itertools.accumulate(batch_sizes(len(items), threads, batch), initial=0))
    futures = submit([range(start, end) for start, end in itertools.pairwise(starts)])
    remaining = set(futures)
    completed = as_completed(futures)
    try:
        for future in completed:
            remaining.discard(future)
            suspect_keys.discard(future.key)
            group = members.pop(future.key)
            if future.status != "error":
                for position, result in zip(group, future.result(), strict=True):
                    yield position, result, None, 1
            else:
                error = future.exception()
                killed = type(error).__name__ == "KilledWorker"
                if killed and len(group) > 1:
                    suspects.extend(group)
                elif killed:
                    deaths = getattr(error, "allowed_failures", 0) + 1
                    yield group[0], None, _killed_text(error), deaths
                else:
                    for position in group:
                        yield position, None, f"{type(error).__name__}: {error}", 1
            future.release()
            next_suspect()
    finally:
        if remaining:
            client.cancel(list(remaining))


def run_unordered(function: Callable[[_T], Any], items: Sequence[_T], *, workers: int = 1,
                  scheduler: Any = None, local_cluster: int | None = None,
                  batch: int | None = None) -> Iterator[tuple[int, Any, str | None]]:
    """Apply a picklable top-level ``function`` to ``items``; yield results as they finish.

    Parameters
    ----------
    function, items
        What to run.
    workers
        Local worker processes (1: serially, in this process).
    scheduler
        Dask scheduler address (``"tcp://host:8786"``) or a connected ``Client``.
    local_cluster
        Start a Dask ``LocalCluster`` of this many worker processes instead.
    batch
        Dask only: items per task (default: :func:`batch_sizes`, guided, up to
        :data:`MAX_BATCH`). A task costs the scheduler a
        few milliseconds; batching short runs keeps that small against the runs.

    Yields
    ------
    tuple
        ``(position in items, result or None, failure text or None)``.
    """
    executor = check_executor(workers, scheduler, local_cluster)
    items = list(items)
    if not items:
        return
    if executor == "serial":
        yield from _serial(function, items)
    elif executor == "processes":
        yield from _processes(function, items, workers)
    else:
        if batch is not None:
            _positive_int("batch", batch)
        with dask_client(scheduler, local_cluster) as client:
            for position, result, failure, _ in dask_outcomes(function, items, client, batch):
                yield position, result, failure
