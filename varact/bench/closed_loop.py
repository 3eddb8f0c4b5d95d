"""Wall time of whole closed-loop runs (``simulate``: controller, actuators, plant, recorder).

The reference case: 60 s of crab3 following a circle of radius 10 m at 1 m/s with its heading
held at pi/4, 100 Hz control (6000 steps), thruster T1 lost at t = 20 s. ``qp`` is timed with
RK4 integration and ``pinv-zeta`` (the source report's unconstrained pseudo-inverse) with RK2,
as the targets state; ``--full`` times every allocator with both. Each run is repeated and the
median and worst wall times reported, with the per-step split from the run's own timings.
"""

from __future__ import annotations

import math
import statistics
import time
from collections.abc import Sequence

__all__ = ["CLOSED_LOOP_TARGETS", "DEFAULT_RUNS", "closed_loop_benchmark", "format_closed_loop"]

#: wall-time targets [s] of 60 s at 100 Hz on the project's 2-core machine
CLOSED_LOOP_TARGETS = {("qp", "rk4"): 0.5, ("pinv-zeta", "rk2"): 0.35}

#: (allocator, integration method) timed by default
DEFAULT_RUNS: tuple[tuple[str, str], ...] = (("qp", "rk4"), ("pinv-zeta", "rk2"))


def _one_run(allocator: str, method: str, duration: float, control_rate: float
             ) -> tuple[float, float, float, float]:
    from varact.guidance import Circle, FixedHeading, PathFollower
    from varact.plant import StepEfficiency, crab3
    from varact.sim.loop import simulate

    vehicle = crab3().with_efficiency({0: StepEfficiency(time=20.0, value=0.0)})
    follower = PathFollower(Circle((0.0, 0.0), 10.0), vehicle.dynamics, speed=1.0,
                            orientation=FixedHeading(math.pi / 4))
    started, cpu = time.perf_counter(), time.process_time()
    result = simulate(vehicle, None, follower, allocator, initial_state=[-4, -12, 0, 0.5, 0, 0],
                      duration=duration, control_rate=control_rate, method=method,
                      progress=False)
    wall, cpu = time.perf_counter() - started, time.process_time() - cpu
    alloc = result.timeseries["alloc_time"].to_numpy()
    return wall, float(1e6 * statistics.median(alloc)), float(alloc.sum()), cpu


def closed_loop_benchmark(
    runs: Sequence[tuple[str, str]] = DEFAULT_RUNS,
    duration: float = 60.0,
    control_rate: float = 100.0,
    repeats: int = 3,
) -> list[dict]:
    """Run the reference closed loop ``repeats`` times per (allocator, method).

    Returns
    -------
    list of dict
        Per run: ``allocator``, ``method``, ``steps``, ``wall_median_s``, ``wall_max_s``,
        ``per_step_us`` (median wall time per control step), ``alloc_median_us`` (build +
        allocate per step), ``alloc_share`` (of the wall time), ``cpu_median_s`` (process CPU
        time) and ``target_s`` (None where the issue sets none).
    """
    rows = []
    _one_run("pinv-zeta", "rk2", 0.5, control_rate)  # imports and first-call costs, untimed
    for name, method in runs:
        results = [_one_run(name, method, duration, control_rate) for _ in range(repeats)]
        walls = [r[0] for r in results]
        steps = round(duration * control_rate)
        median = statistics.median(walls)
        rows.append({
            "allocator": name, "method": method, "steps": steps, "wall_median_s": median,
            "wall_max_s": max(walls), "per_step_us": 1e6 * median / steps,
            "alloc_median_us": statistics.median(r[1] for r in results),
            "alloc_share": statistics.median(r[2] / r[0] for r in results),
            "cpu_median_s": statistics.median(r[3] for r in results),
            "target_s": CLOSED_LOOP_TARGETS.get((name, method)),
        })
    return rows


def format_closed_loop(rows: list[dict]) -> str:
    """A Markdown table of :func:`closed_loop_benchmark` rows."""
    lines = ["| allocator | method | steps | wall median s | wall max s | CPU median s "
             "| per step us | build+allocate median us | share of wall | target s |",
             "|---|---|---:|---:|---:|---:|---:|---:|---:|---:|"]
    for row in rows:
        target = "-" if row["target_s"] is None else f"{row['target_s']:.2f}"
        lines.append(f"| {row['allocator']} | {row['method']} | {row['steps']} | "
                     f"{row['wall_median_s']:.3f} | {row['wall_max_s']:.3f} | "
                     f"{row['cpu_median_s']:.3f} | "
                     f"{row['per_step_us']:.1f} | {row['alloc_median_us']:.1f} | "
                     f"{100 * row['alloc_share']:.0f} % | {target} |")
    return "\n".join(lines)
