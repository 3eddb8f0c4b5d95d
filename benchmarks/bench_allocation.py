"""Allocation benchmark harness: ``python benchmarks/bench_allocation.py [--quick] [...]``.

A thin wrapper around ``varact bench`` (see varact/bench.py for what is timed); writes the
Markdown table to benchmarks/results/allocation.md unless ``--output`` is given.
"""

from __future__ import annotations

import pathlib
import sys

from varact.bench import main

if __name__ == "__main__":
    argv = sys.argv[1:]
    if "--output" not in argv:
        out = pathlib.Path(__file__).parent / "results" / "allocation.md"
        out.parent.mkdir(exist_ok=True)
        argv += ["--output", str(out)]
    sys.exit(main(argv))
