"""``varact bench``: every benchmark of varact, in one place.

- :mod:`varact.bench.headline`: the control step, ``qp`` and ``hqp`` against the bare DAQP
  solve of the same QPs, in one run (the default table);
- :mod:`varact.bench.guidance`: the guidance part of the step for laws C, C' and vectoring,
  and the law selector;
- :mod:`varact.bench.closed_loop`: wall time of 60 s closed-loop runs;
- :mod:`varact.bench.allocation`: every allocator and QP backend on many problem shapes, with
  and without the problem build, next to qpsolvers / lsq_linear / numpy baselines (``--full``).

Benchmarks, not tests: the numbers depend on the machine and its load. Run ``varact bench``
(under a minute) or ``varact bench --full`` (every backend and case); ``python -m varact.bench``
does the same. Snapshots of results are kept in ``benchmarks/results/``.
"""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Sequence
from typing import Any

__all__ = ["add_parser", "main", "run"]

DESCRIPTION = """\
Time varact's control step and allocators next to the bare QP solver, in one run.

Default (under a minute): the controller step (law C with orientation, qp, daqp), qp.allocate
and hqp.allocate (two levels) on built problems, each with the bare DAQP solve of the same QP,
the guidance part of the step for laws C, C' and vectoring and the law selector, then 60 s of
crab3 in closed loop (qp with RK4, pinv-zeta with RK2). Medians and 99th
percentiles in microseconds, ratios to the bare solve, and the targets.

--full adds every allocator and QP backend on every problem shape (nominal, lost thruster,
dead zones), with and without the problem build, and the closed loop of every allocator.
"""


def add_parser(subparsers: Any) -> argparse.ArgumentParser:
    """Add the ``bench`` sub-command."""
    parser = subparsers.add_parser(
        "bench", help="time the controller step and the allocators against the bare solver",
        description=DESCRIPTION, formatter_class=argparse.RawDescriptionHelpFormatter)
    _arguments(parser)
    return parser


def _names(values: list[str] | None) -> list[str] | None:
    """``--allocators a,b c`` -> ["a", "b", "c"] (commas and spaces both separate)."""
    if values is None:
        return None
    names = [name.strip() for value in values for name in value.split(",") if name.strip()]
    return names


def _arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--full", action="store_true",
                        help="every allocator, backend and problem shape (several minutes)")
    from varact.commands._common import add_allocators_argument

    add_allocators_argument(parser, help="allocators of the --full table and the closed loop, "
                            "comma- or space-separated (default: every built-in)")
    parser.add_argument("--solvers", nargs="+", metavar="NAME",
                        help="QP backends of the --full table (default: every installed one)")
    parser.add_argument("--steps", type=int, default=1500,
                        help="control steps replayed per headline round (default 1500)")
    parser.add_argument("--rounds", type=int, default=3,
                        help="interleaved headline rounds (default 3)")
    parser.add_argument("--repeat", type=int, default=500,
                        help="timed calls per row of the --full table (default 500)")
    parser.add_argument("--runs", type=int, default=3,
                        help="closed-loop runs per allocator (default 3)")
    parser.add_argument("--no-closed-loop", action="store_true",
                        help="skip the closed-loop runs")
    parser.add_argument("--output", metavar="FILE", help="also write the tables to FILE")


def _check(args: argparse.Namespace) -> tuple[list[str] | None, list[str] | None]:
    """Check every name and count before anything runs (ValidationError on a bad one)."""
    from varact.allocation import available_backends
    from varact.errors import ValidationError

    for name in ("steps", "rounds", "repeat", "runs"):
        value = getattr(args, name)
        if value < 1:
            raise ValidationError(f"--{name}", "an integer >= 1", value)
    allocators = args.allocators  # checked while parsing (commands._common.AllocatorList)
    solvers = _names(args.solvers)
    if solvers is not None:
        if not solvers:
            raise ValidationError("--solvers", "at least one backend name", "''")
        known = available_backends()
        unknown = [name for name in solvers if name not in known]
        if unknown:
            raise ValidationError("--solvers", "installed QP backends: " + ", ".join(known),
                                  ", ".join(unknown))
    if args.output:
        from pathlib import Path

        folder = Path(args.output).expanduser().resolve().parent
        if not folder.is_dir():
            raise ValidationError("--output", "a file in an existing folder", args.output)
    return allocators, solvers


def run(args: argparse.Namespace) -> int:
    """Run ``varact bench``; returns the exit status."""
    from varact.errors import VaractError

    try:
        allocators, solvers = _check(args)
    except VaractError as error:
        print(f"varact: error: {error}", file=sys.stderr)
        return 2
    from varact.bench.closed_loop import DEFAULT_RUNS, closed_loop_benchmark, format_closed_loop
    from varact.bench.headline import format_headline, headline

    started = time.perf_counter()
    parts = []

    def show(title: str, table: str) -> None:
        text = f"## {title}\n\n{table}\n"
        print(text, flush=True)
        parts.append(text)

    print("varact bench: headline (controller step and allocators vs bare daqp)...",
          file=sys.stderr, flush=True)
    show("Control step and allocation vs the bare DAQP solve (same QPs, same run)",
         format_headline(headline(steps=args.steps, rounds=args.rounds)))
    from varact.bench.guidance import format_guidance, guidance_benchmark

    print("varact bench: guidance (each law and the selector)...", file=sys.stderr, flush=True)
    show("Guidance per law (recorded closed loops replayed) and the selector",
         format_guidance(guidance_benchmark(steps=args.steps, rounds=args.rounds)))
    if args.full:
        from varact.bench.allocation import DEFAULT_ALLOCATORS, benchmark, format_table

        chosen = DEFAULT_ALLOCATORS if allocators is None else tuple(
            (name, {}) for name in allocators)
        rows = benchmark(chosen, solvers=solvers, repeat=args.repeat,
                         progress=lambda text: print(text, file=sys.stderr, flush=True))
        show("Every allocator and backend on every problem shape", format_table(rows))
    if not args.no_closed_loop:
        if allocators is not None:
            runs = [(name, method) for name in allocators for method in ("rk4", "rk2")]
        elif args.full:
            from varact.allocation import available

            runs = [(name, method) for name in available() for method in ("rk4", "rk2")]
        else:
            runs = list(DEFAULT_RUNS)
        print("varact bench: closed loop (60 s of crab3 at 100 Hz)...", file=sys.stderr,
              flush=True)
        show("Closed loop: 60 s of crab3 at 100 Hz, T1 lost at 20 s "
             f"({args.runs} runs each)",
             format_closed_loop(closed_loop_benchmark(runs, repeats=args.runs)))
    print(f"varact bench: {time.perf_counter() - started:.0f} s", file=sys.stderr)
    if args.output:
        from varact.sim.output import write_text

        write_text(args.output, "\n".join(parts))
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """Run the benchmark as a script (``python -m varact.bench``)."""
    parser = argparse.ArgumentParser(prog="varact bench", description=DESCRIPTION,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    _arguments(parser)
    return run(parser.parse_args(argv))
