"""Sweep throughput: the same short runs serially, in 2 local processes, on a Dask LocalCluster.

    python benchmarks/bench_sweep.py [--runs 200] [--duration 2.0] [--output FILE.md]

Each executor runs the same sweep (crab3 on a circle, initial offset varied, ``--runs`` runs
of ``--duration`` s at 50 Hz) into its own store. Reported per executor: elapsed wall time,
runs per second, speed-up over serial, and the executor's dead time per run:
``(elapsed x workers - sum of the runs' own wall times) / runs``, which is what the executor
costs per run (start-up, pickling, scheduling, idle tail), and is less sensitive than the
elapsed time to other load on the machine. The Dask overhead is the elapsed time against the
local processes'. CPU per run is the CPU time of this process and all its descendants (the
workers, the Dask scheduler and nannies) over the campaign, per run: what each executor costs
in computing, whatever else the machine runs. The LocalCluster's start-up and its workers'
first import of varact are timed apart (a long campaign pays them once). All stores must
hold the same numbers.
"""

from __future__ import annotations

import argparse
import contextlib
import os
import resource
import tempfile
import time
from pathlib import Path

import numpy as np
import psutil

from varact.sim.campaign import TIMING_METRICS
from varact.sim.executors import dask_client
from varact.sim.output import write_text
from varact.sim.store import load_store
from varact.sim.sweep import parse_sweep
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


def timed(sweep, store: Path, **executor) -> dict:
    cpu = cpu_seconds()
    started = time.perf_counter()
    outcome = run_sweep(sweep, store, **executor)
    elapsed = time.perf_counter() - started
    assert outcome.ran == outcome.total and outcome.failed == 0, outcome
    return {"elapsed": elapsed, "work": float(outcome.frame["wall_time"].sum()),
            "cpu": cpu_seconds() - cpu, "frame": outcome.frame}


def same_numbers(a, b) -> bool:
    drop = ["wall_time", *[c for c in TIMING_METRICS if c in a.columns]]
    left = a.drop(columns=drop).sort_values("key").reset_index(drop=True)
    right = b.drop(columns=drop).sort_values("key").reset_index(drop=True)
    return left.equals(right)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=200)
    parser.add_argument("--duration", type=float, default=2.0)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--repeat", type=int, default=1,
                        help="trials per executor, interleaved; the best is reported")
    parser.add_argument("--output", type=Path, help="also write the table (markdown) here")
    args = parser.parse_args()
    sweep = make_sweep(args.runs, args.duration)
    load_before = os.getloadavg()
    rows = {}
    names = ["serial", f"{args.workers} local processes",
             f"Dask LocalCluster, {args.workers} workers"]
    with tempfile.TemporaryDirectory() as folder:
        base = Path(folder)
        started = time.perf_counter()
        with dask_client(local_cluster=args.workers) as client:  # as --local-cluster N
            cluster_start = time.perf_counter() - started
            started = time.perf_counter()  # the workers import varact on their first runs
            timed(make_sweep(2 * args.workers, 0.1), base / "warm-up.parquet",
                  scheduler=client)
            warm_up = time.perf_counter() - started
            for trial in range(args.repeat):  # interleaved, best of the trials
                options = [{}, {"workers": args.workers}, {"scheduler": client}]
                for index, (name, executor) in enumerate(zip(names, options, strict=True)):
                    row = timed(sweep, base / f"{trial}-{index}.parquet", **executor)
                    if name not in rows or row["elapsed"] < rows[name]["elapsed"]:
                        rows[name] = row
        frames = [row["frame"] for row in rows.values()]
        assert all(same_numbers(frames[0], frame) for frame in frames[1:])
        assert all(len(load_store(p)) == args.runs for p in base.glob("*-2.parquet"))
    load_after = os.getloadavg()
    serial = rows[names[0]]["elapsed"]
    processes = rows[names[1]]["elapsed"]
    lines = [
        f"# Sweep throughput: {args.runs} runs of {args.duration:g} s (crab3, circle, qp, "
        f"50 Hz), best of {args.repeat}",
        "",
        f"Machine: {os.cpu_count()} CPUs; load average before {load_before[0]:.1f}, after "
        f"{load_after[0]:.1f} (other work on the machine slows every row).",
        "",
        "| executor | elapsed [s] | runs/s | speed-up vs serial | dead time per run [ms] | "
        "elapsed vs local processes | CPU per run [ms] | CPU vs local processes |",
        "|---|---:|---:|---:|---:|---:|---:|---:|",
    ]
    cpu_processes = rows[names[1]]["cpu"]
    for name, row in rows.items():
        workers = 1 if name == "serial" else args.workers
        dead = (row["elapsed"] * workers - row["work"]) / args.runs * 1e3
        versus = "" if name == "serial" else f"{(row['elapsed'] / processes - 1) * 100:+.1f} %"
        cpu_versus = "" if name == "serial" else f"{(row['cpu'] / cpu_processes - 1) * 100:+.1f} %"
        lines.append(f"| {name} | {row['elapsed']:.2f} | {args.runs / row['elapsed']:.1f} | "
                     f"{serial / row['elapsed']:.2f}x | {dead:.1f} | {versus} | "
                     f"{row['cpu'] / args.runs * 1e3:.1f} | {cpu_versus} |")
    lines += ["", f"Dask LocalCluster start-up {cluster_start:.1f} s, its workers' first runs "
              f"(importing varact) {warm_up:.1f} s: not in the Dask row.",
              f"Mean run wall time inside the executor: serial "
              f"{rows['serial']['work'] / args.runs * 1e3:.0f} ms."]
    text = "\n".join(lines) + "\n"
    print(text)
    if args.output:
        write_text(args.output, text)


if __name__ == "__main__":
    main()
