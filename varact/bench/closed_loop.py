"""Wall-time benchmark of the closed loop (not a test: numbers depend on the machine).

The reference case of the closed-loop issue: 60 s of crab3 following a circle of radius 10 m at
100 Hz control (6000 control steps), thruster T1 lost at t = 20 s, heading held. Each
allocator's run is repeated and the median and worst wall times reported.
"""

from __future__ import annotations

import math
import statistics
import time
from collections.abc import Sequence

__all__ = ["CLOSED_LOOP_TARGETS", "closed_loop_benchmark", "format_closed_loop"]

#: wall-time targets [s] of 60 s at 100 Hz on the project's 2-core machine
CLOSED_LOOP_TARGETS = {"qp": 1.5, "pinv-zeta": 1.0}


def _one_run(allocator: str, duration: float, control_rate: float) -> tuple[float, float]:
    from varact.guidance import Circle, FixedHeading, PathFollower
    from varact.plant import StepEfficiency, crab3
    from varact.sim.loop import simulate

    vehicle = crab3().with_efficiency({0: StepEfficiency(time=20.0, value=0.0)})
    follower = PathFollower(Circle((0.0, 0.0), 10.0), vehicle.dynamics, speed=1.0,
                            orientation=FixedHeading(math.pi / 4))
    started = time.perf_counter()
    result = simulate(vehicle, None, follower, allocator, initial_state=[-4, -12, 0, 0.5, 0, 0],
                      duration=duration, control_rate=control_rate, progress=False)
    wall = time.perf_counter() - started
    return wall, float(result.metrics["alloc_time_median_us"])


def closed_loop_benchmark(
    allocators: Sequence[str] = ("pinv-zeta", "qp", "hqp", "wls"),
    duration: float = 60.0,
    control_rate: float = 100.0,
    repeats: int = 3,
) -> list[dict]:
    """Run the reference closed loop ``repeats`` times per allocator.

    Returns
    -------
    list of dict
        Per allocator: ``allocator``, ``steps``, ``wall_median_s``, ``wall_max_s``,
        ``per_step_us`` (median wall time per control step), ``alloc_median_us`` and
        ``target_s`` (None where the issue sets none).
    """
    rows = []
    for name in allocators:
        walls, allocs = zip(*(_one_run(name, duration, control_rate) for _ in range(repeats)),
                            strict=True)
        steps = round(duration * control_rate)
        median = statistics.median(walls)
        rows.append({
            "allocator": name, "steps": steps, "wall_median_s": median,
            "wall_max_s": max(walls), "per_step_us": 1e6 * median / steps,
            "alloc_median_us": statistics.median(allocs),
            "target_s": CLOSED_LOOP_TARGETS.get(name),
        })
    return rows


def format_closed_loop(rows: list[dict]) -> str:
    """A plain-text table of :func:`closed_loop_benchmark` rows."""
    lines = [f"{'allocator':12s} {'steps':>6s} {'wall median [s]':>16s} {'wall max [s]':>13s} "
             f"{'per step [us]':>14s} {'alloc median [us]':>18s} {'target [s]':>11s}"]
    for row in rows:
        target = "-" if row["target_s"] is None else f"{row['target_s']:.1f}"
        lines.append(f"{row['allocator']:12s} {row['steps']:6d} {row['wall_median_s']:16.3f} "
                     f"{row['wall_max_s']:13.3f} {row['per_step_us']:14.1f} "
                     f"{row['alloc_median_us']:18.1f} {target:>11s}")
    return "\n".join(lines)
