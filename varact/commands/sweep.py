"""``varact sweep FILE.toml``: a grid or random sample of runs into a tidy result store.

Every run is resolved and checked before anything runs; the runs already in the store
(``OUT/runs.parquet``) are skipped, so the same command finishes a campaign that was stopped.
Serially, in local processes (``--workers N``), on a Dask cluster (``--scheduler ADDR``) or on
a Dask LocalCluster started for the campaign (``--local-cluster N``). Figures of each metric
against the swept parameters are written next to the store.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from varact.commands._common import fail, guarded

#: name of the result store inside the output folder
STORE_NAME = "runs.parquet"


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``sweep`` sub-command."""
    parser = subparsers.add_parser(
        "sweep", help="run a grid or random sample of scenario variations into a result store",
        description="Run every variation of a scenario described by a sweep file's [sweep] "
                    "table, keep one row per run in OUT/runs.parquet (runs already stored "
                    "are skipped) and draw each metric against the swept parameters.")
    parser.add_argument("file", help="sweep file (TOML with a [sweep] table), or the name of "
                        "a library sweep (varact/scenarios/library/sweeps)")
    parser.add_argument("--out", type=Path, help="output folder (default ./varact-runs/NAME)")
    parser.add_argument("--workers", type=int, default=1,
                        help="number of local processes (default 1: serially)")
    parser.add_argument("--scheduler", help="Dask scheduler address (e.g. tcp://host:8786); "
                        "needs varact[dask]")
    parser.add_argument("--local-cluster", type=int, metavar="N",
                        help="start a Dask LocalCluster of N worker processes")
    parser.add_argument("--batch", type=int, metavar="N",
                        help="with Dask: runs per task (default: up to 8, fewer towards the "
                        "end)")
    parser.add_argument("--retry-failed", action="store_true",
                        help="run again the stored runs that failed or were lost")
    parser.add_argument("--force", action="store_true",
                        help="delete an existing store first and run everything")
    parser.add_argument("--dry-run", action="store_true",
                        help="resolve and check every run, list them, run nothing")
    parser.add_argument("--no-figures", action="store_true", help="skip the figures")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")


def _sweep_file(name: str) -> Path:
    path = Path(name)
    if path.exists():
        return path
    from varact.sim.sweep import library_sweeps

    sweeps = library_sweeps()
    if name in sweeps:
        return sweeps[name]
    from varact.errors import ScenarioError

    raise ScenarioError(name, "<file>", "a sweep file or a library sweep: "
                        + ", ".join(sweeps), "no such file")


def _report(outcome) -> None:
    frame = outcome.frame
    print(f"{outcome.total} runs: {outcome.skipped} already stored, {outcome.ran} run now "
          f"({outcome.failed} failed)")
    if len(frame):
        counts = frame.groupby("allocator")["status"].value_counts().unstack(fill_value=0)
        print(counts.to_string())
    for _, row in frame[frame["status"] != "ok"].head(5).iterrows():
        print(f"varact: run {row['run']} ({row['allocator']}) {row['status']}: "
              f"{str(row['error']).splitlines()[-1] if row['error'] else ''}")


@guarded
def run(args: argparse.Namespace) -> int:
    """Load, resolve, run what is missing, report, draw."""
    from varact.sim.progress import RunProgress
    from varact.sim.sweep import load_sweep, resolve_runs, summarise

    try:
        from varact.sim.sweep_runner import run_sweep
    except ImportError as error:
        return fail(str(error))

    sweep = load_sweep(_sweep_file(args.file))
    if args.dry_run:
        runs = resolve_runs(sweep)
        print(summarise(runs))
        print(f"{len(runs)} runs, all valid")
        return 0
    out = args.out or Path("varact-runs") / sweep.name
    bars: list[RunProgress] = []

    def progress(total: int) -> RunProgress:
        bars.append(RunProgress(total, sweep.name, enabled=not args.no_progress))
        return bars[-1]

    try:
        outcome = run_sweep(sweep, out / STORE_NAME, workers=args.workers,
                            scheduler=args.scheduler, local_cluster=args.local_cluster,
                            batch=args.batch,
                            progress=progress, retry_failed=args.retry_failed,
                            fresh=args.force)
    except ImportError as error:
        return fail(str(error))
    except (OSError, TimeoutError) as error:  # e.g. no Dask scheduler at that address
        return fail(f"cannot run the sweep on {args.scheduler or 'this machine'}: {error}",
                    status=1)
    except KeyboardInterrupt:
        for bar in bars:
            bar.close()
        print(f"varact: interrupted; the finished runs are in {out / STORE_NAME}; run the "
              "same command again to finish the rest")
        return 130
    finally:
        for bar in bars:
            bar.close()
    _report(outcome)
    written = [outcome.store]
    if not args.no_figures and (outcome.frame["status"] == "ok").any():
        from varact.sim.sweep import parameter_names
        from varact.viz.sweep import save_sweep_figures

        written += save_sweep_figures(outcome.frame, out, parameter_names(sweep),
                                      sweep.metrics)
    print(f"wrote {len(written)} files to {out}")
    return 1 if outcome.frame["status"].ne("ok").any() else 0
