"""Closed-loop wall time: 60 s of crab3 at 100 Hz per allocator (run: python benchmarks/...)."""

from varact.sim.benchmark import closed_loop_benchmark, format_closed_loop

if __name__ == "__main__":
    print(format_closed_loop(closed_loop_benchmark()))
