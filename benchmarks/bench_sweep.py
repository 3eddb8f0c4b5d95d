"""Sweep throughput: the same short runs serially, in 2 local processes, on a Dask LocalCluster.

    python benchmarks/bench_sweep.py [--runs 200] [--duration 2.0] [--repeat 3]
                                     [--dask-defaults] [--output FILE.md]

Each executor runs the same sweep (crab3 on a circle, initial offset varied, ``--runs`` runs
of ``--duration`` s at 50 Hz) into its own store; the trials are interleaved and the best
of ``--repeat`` is kept per executor. Nothing else of the benchmark is alive while a row is
timed: the Dask cluster is started for its own row and closed after it (an idle cluster
alone takes a few % of the cores from the other rows).

Start-up is timed apart, for both parallel executors: the LocalCluster's start and its
workers' first runs (importing varact), and the local pool's start (forking its workers,
their first run); a long campaign pays it once. The Dask row excludes it; the local
processes' row includes its pool start (``run_unordered`` starts a pool per campaign), and
the comparison of the two subtracts it ("vs local processes").

Reported per executor: elapsed wall time, runs per second, speed-up over serial, the
executor's dead time per run ``(elapsed x workers - sum of the runs' own wall times) /
runs`` (what the executor costs per run: pickling, scheduling, idle tail), and the CPU time
per run of this process and all its descendants (workers, Dask scheduler and nannies) over
the campaign: what each executor costs in computing, whatever else the machine runs.
``--dask-defaults`` adds a row for a LocalCluster with Dask's default worker settings (the
statistical profiler on, frequent polls: see ``varact.sim.executors.LOCAL_CLUSTER_CONFIG``).
All stores must hold the same numbers.
"""

from __future__ import annotations

import argparse
import contextlib
import os
import resource
import sys
import tempfile
import time
from pathlib import Path

import dask
import dask.distributed  # noqa: F401 - registers the distributed.* settings
import numpy as np
import psutil

from varact.sim.campaign import TIMING_METRICS
from varact.sim.executors import LOCAL_CLUSTER_CONFIG, dask_client, run_unordered
from varact.sim.output import write_text
from varact.sim.store import load_store
from varact.sim.sweep import execute_run, parse_sweep, resolve_runs
from varact.sim.sweep_runner import run_sweep

SCENARIO = {
    "scenario": {"name": "bench-circle", "duration": 2.0, "control_rate": 50.0},
    "vehicle": {"preset": "crab3"},
    "path": {"type": "circle", "center": [0.0, 0.0], "radius": 10.0},
    "guidance": {"speed": 1.0},
    "allocation": {"allocator": "qp"},
    "initial": {"state": [0.0, -11.0, 0.0, 0.5, 0.0, 0.0]},
}


def make_sweep(runs: int, duration: float):
    offsets = [float(v) for v in np.linspace(-12.0, -8.0, runs)]
    data = {**SCENARIO, "sweep": {
        "name": "bench", "duration": duration,
        "metrics": ["settled", "y1_max", "energy", "saturation_fraction"],
        "parameters": [{"key": "initial.state[1]", "values": offsets}]}}
    return parse_sweep(data, "bench_sweep.py")


def cpu_seconds() -> float:
    """CPU time [s] of this process, its reaped children and its living descendants."""
    total = 0.0
    for who in (resource.RUSAGE_SELF, resource.RUSAGE_CHILDREN):
        usage = resource.getrusage(who)
        total += usage.ru_utime + usage.ru_stime
    for child in psutil.Process().children(recursive=True):
        with contextlib.suppress(psutil.Error):
            times = child.cpu_times()
            total += times.user + times.system
    return total


def machine_busy_seconds() -> float:
    """CPU time [s] the machine's processes have used, and the hypervisor taken (steal),
    on every CPU since boot (``guest`` times are already counted in ``user`` / ``nice``)."""
    times = psutil.cpu_times()._asdict()
    return sum(value for name, value in times.items()
               if name not in ("idle", "iowait", "guest", "guest_nice"))


#: ``--quiet-below``: the busy fraction [%] of the machine's CPUs to wait for before a row
QUIET = {"below": None, "wait": 60.0}


def wait_for_quiet() -> float:
    """Wait (at most ``QUIET["wait"]`` s) until the CPUs are less busy than ``QUIET["below"]``
    % over one second; return the busy % last seen (other work on the shared machine)."""
    deadline = time.monotonic() + QUIET["wait"]
    while True:
        busy = psutil.cpu_percent(interval=1.0)
        if QUIET["below"] is None or busy < QUIET["below"] or time.monotonic() > deadline:
            return busy


def timed(sweep, store: Path, **executor) -> dict:
    busy = wait_for_quiet()
    machine = machine_busy_seconds()
    cpu = cpu_seconds()
    started = time.perf_counter()
    outcome = run_sweep(sweep, store, **executor)
    elapsed = time.perf_counter() - started
    cpu = cpu_seconds() - cpu
    others = machine_busy_seconds() - machine - cpu
    assert outcome.ran == outcome.total and outcome.failed == 0, outcome
    return {"elapsed": elapsed, "work": float(outcome.frame["wall_time"].sum()),
            "cpu": cpu, "frame": outcome.frame, "busy": busy, "others": max(others, 0.0)}


def pool_start(workers: int, duration: float) -> float:
    """Wall time [s] of a local pool's start: the same tiny sweep with and without the pool."""
    tiny = make_sweep(workers, duration)
    with tempfile.TemporaryDirectory() as folder:
        run_sweep(tiny, Path(folder) / "serial.parquet")  # this process is warm
        pooled = timed(tiny, Path(folder) / "pool.parquet", workers=workers)
    return pooled["elapsed"] - pooled["work"] / workers


@contextlib.contextmanager
def dask_defaults_client(workers: int):
    """A LocalCluster as :func:`dask_client` starts it, but with Dask's worker settings."""
    from dask.distributed import Client, LocalCluster

    with dask.config.set(DASK_DEFAULTS), \
            LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                         dashboard_address=None) as cluster, Client(cluster) as client:
        yield client


def dask_row(sweep, store: Path, workers: int, defaults: bool = False) -> dict:
    """Start a LocalCluster (as --local-cluster N), warm its workers, time the sweep."""
    started = time.perf_counter()
    with (dask_defaults_client(workers) if defaults
          else dask_client(local_cluster=workers)) as client:
        client.wait_for_workers(workers)
        cluster = time.perf_counter() - started
        started = time.perf_counter()  # the workers import varact on their first runs
        run_sweep(make_sweep(2 * workers, sweep.duration), store.with_suffix(".warm.parquet"),
                  scheduler=client)
        warm = time.perf_counter() - started
        row = timed(sweep, store, scheduler=client)
    return {**row, "start": cluster + warm, "start_text": f"cluster {cluster:.1f} s + "
            f"first runs {warm:.1f} s"}


def executor_cost(runs, **executor) -> dict:
    """Run ``runs`` through ``run_unordered`` (no store): elapsed, CPU of the process tree,
    and the CPU the runs' own threads used (``execute_run``'s ``cpu_time``)."""
    cpu = cpu_seconds()
    started = time.perf_counter()
    outcomes = [outcome for _, outcome, _ in run_unordered(execute_run, runs, **executor)]
    elapsed = time.perf_counter() - started
    assert len(outcomes) == len(runs) and all(o["status"] == "ok" for o in outcomes)
    return {"elapsed": elapsed, "cpu": cpu_seconds() - cpu,
            "runs_cpu": sum(outcome["cpu_time"] for outcome in outcomes)}


def paired(args, sweep) -> list[str]:
    """Local processes and Dask back to back, ``args.pairs`` times, in alternating order.

    On a shared (virtual) machine the speed of a core drifts by tens of % over seconds
    even when no other process runs, so two rows timed apart differ by more than the
    executors do. Measured here, per pair: the elapsed and CPU ratios, and each executor's
    own CPU per run (the CPU of the whole process tree minus what the runs' threads used:
    pickling, scheduling, the workers' and the scheduler's event loops), relative to the
    runs' CPU, which cancels most of the drift. The cluster stays up (idle during the local
    rows: its CPU is counted in theirs)."""
    runs = resolve_runs(sweep)
    elapsed, cpu, local_cost, dask_cost = [], [], [], []
    with dask_client(local_cluster=args.workers) as client:
        client.wait_for_workers(args.workers)
        executor_cost(runs[:2 * args.workers], scheduler=client)  # warm the workers
        for pair in range(args.pairs):
            order = [("local", {"workers": args.workers}), ("dask", {"scheduler": client})]
            rows = {}
            for name, executor in order if pair % 2 == 0 else order[::-1]:
                wait_for_quiet()
                rows[name] = executor_cost(runs, **executor)
            local, dask_row_ = rows["local"], rows["dask"]
            elapsed.append(dask_row_["elapsed"] / local["elapsed"] - 1)
            cpu.append(dask_row_["cpu"] / local["cpu"] - 1)
            local_cost.append(local["cpu"] / local["runs_cpu"] - 1)
            dask_cost.append(dask_row_["cpu"] / dask_row_["runs_cpu"] - 1)
            print(f"pair {pair}: Dask vs local processes: elapsed {elapsed[-1] * 100:+.1f} %, "
                  f"CPU {cpu[-1] * 100:+.1f} %; executor CPU over the runs' own: local "
                  f"{local_cost[-1] * 100:.1f} %, Dask {dask_cost[-1] * 100:.1f} %",
                  file=sys.stderr, flush=True)

    def spread(values: list[float]) -> str:
        low, mid, high = np.percentile(np.array(values) * 100, [25, 50, 75])
        return f"median {mid:+.1f} % (quartiles {low:+.1f} %, {high:+.1f} %)"

    extra = np.array(dask_cost) - np.array(local_cost)
    return [f"Dask LocalCluster vs {args.workers} local processes, {args.pairs} back-to-back "
            f"pairs of {args.runs} runs (no store): elapsed {spread(elapsed)}; CPU "
            f"{spread(cpu)}.",
            "",
            f"Executor CPU on top of the runs' own CPU: local processes {spread(local_cost)}, "
            f"Dask {spread(dask_cost)}; Dask's extra per run, relative to a run's CPU: "
            f"{spread(list(extra))}."]


def same_numbers(a, b) -> bool:
    drop = ["wall_time", *[c for c in TIMING_METRICS if c in a.columns]]
    left = a.drop(columns=drop).sort_values("key").reset_index(drop=True)
    right = b.drop(columns=drop).sort_values("key").reset_index(drop=True)
    return left.equals(right)


#: Dask's own values (its defaults, unless configured here) of what varact's LocalCluster sets
DASK_DEFAULTS = {key: dask.config.get(key) for key in LOCAL_CLUSTER_CONFIG}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=200)
    parser.add_argument("--duration", type=float, default=2.0)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--repeat", type=int, default=1,
                        help="trials per executor, interleaved; the best is reported")
    parser.add_argument("--dask-defaults", action="store_true",
                        help="add a LocalCluster row with Dask's default worker settings")
    parser.add_argument("--quiet-below", type=float, metavar="PERCENT",
                        help="before each row, wait (up to 60 s) until the machine's CPUs are "
                        "less busy than this over 1 s")
    parser.add_argument("--pairs", type=int, default=0, metavar="K",
                        help="then K back-to-back pairs of local processes and Dask (order "
                        "alternating, one cluster kept up): the median ratio")
    parser.add_argument("--output", type=Path, help="also write the table (markdown) here")
    args = parser.parse_args()
    QUIET["below"] = args.quiet_below
    sweep = make_sweep(args.runs, args.duration)
    load_before = os.getloadavg()
    serial_name = "serial"
    local_name = f"{args.workers} local processes"
    dask_name = f"Dask LocalCluster, {args.workers} workers"
    default_name = f"{dask_name}, Dask's default worker settings"
    rows: dict[str, dict] = {}

    def keep(name: str, row: dict) -> None:
        print(f"trial: {name}: elapsed {row['elapsed']:.2f} s, CPU {row['cpu']:.2f} s, "
              f"CPUs busy before {row['busy']:.0f} %, others' CPU during "
              f"{row['others']:.2f} s", file=sys.stderr, flush=True)
        if name not in rows or row["elapsed"] < rows[name]["elapsed"]:
            rows[name] = row

    with tempfile.TemporaryDirectory() as folder:
        base = Path(folder)
        for trial in range(args.repeat):  # interleaved, best of the trials
            keep(serial_name, timed(sweep, base / f"{trial}-serial.parquet"))
            start = pool_start(args.workers, 0.1)
            keep(local_name, {**timed(sweep, base / f"{trial}-local.parquet",
                                      workers=args.workers),
                              "start": start, "start_text": f"pool {start:.2f} s"})
            keep(dask_name, dask_row(sweep, base / f"{trial}-dask.parquet", args.workers))
            if args.dask_defaults:
                keep(default_name, dask_row(sweep, base / f"{trial}-default.parquet",
                                            args.workers, defaults=True))
        frames = [row["frame"] for row in rows.values()]
        assert all(same_numbers(frames[0], frame) for frame in frames[1:])
        assert all(len(load_store(p)) == args.runs for p in base.glob("*-dask.parquet"))
    load_after = os.getloadavg()
    serial = rows[serial_name]["elapsed"]
    local = rows[local_name]
    local_elapsed = local["elapsed"] - local["start"]  # both without their start-up
    lines = [
        f"# Sweep throughput: {args.runs} runs of {args.duration:g} s (crab3, circle, qp, "
        f"50 Hz), best of {args.repeat}",
        "",
        f"Machine: {os.cpu_count()} CPUs; load average before {load_before[0]:.1f}, after "
        f"{load_after[0]:.1f} (other work on the machine slows every row).",
        "",
        "| executor | elapsed [s] | runs/s | speed-up vs serial | dead time per run [ms] | "
        "elapsed vs local processes | CPU per run [ms] | CPU vs local processes | "
        "start-up (not in elapsed) | CPUs busy before [%] | other processes' CPU during "
        "[s] |",
        "|---|---:|---:|---:|---:|---:|---:|---:|---|---:|---:|",
    ]
    for name, row in rows.items():
        workers = 1 if name == serial_name else args.workers
        dead = (row["elapsed"] * workers - row["work"]) / args.runs * 1e3
        parallel = name not in (serial_name, local_name)
        versus = f"{(row['elapsed'] / local_elapsed - 1) * 100:+.1f} %" if parallel else ""
        cpu_versus = (f"{(row['cpu'] / local['cpu'] - 1) * 100:+.1f} %"
                      if parallel else "")
        start = row.get("start_text", "")
        if name == local_name:
            start += " (in elapsed)"
        lines.append(f"| {name} | {row['elapsed']:.2f} | {args.runs / row['elapsed']:.1f} | "
                     f"{serial / row['elapsed']:.2f}x | {dead:.1f} | {versus} | "
                     f"{row['cpu'] / args.runs * 1e3:.1f} | {cpu_versus} | {start} | "
                     f"{row['busy']:.0f} | {row['others']:.2f} |")
    lines += ["", "Elapsed vs local processes: against the local row without its pool "
              f"start ({local_elapsed:.2f} s). Mean run wall time inside the executor: "
              + ", ".join(f"{name} {row['work'] / args.runs * 1e3:.1f} ms"
                          for name, row in rows.items()) + "."]
    if args.pairs:
        lines += ["", *paired(args, sweep)]
    text = "\n".join(lines) + "\n"
    print(text)
    if args.output:
        write_text(args.output, text)


if __name__ == "__main__":
    main()
