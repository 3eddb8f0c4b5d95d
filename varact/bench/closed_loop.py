"""Wall time of whole closed-loop runs (``simulate``: controller, actuators, plant, recorder).

The reference case: 60 s of crab3 following a circle of radius 10 m at 1 m/s with its heading
held at pi/4, 100 Hz control (6000 steps), thruster T1 lost at t = 20 s. ``qp`` is timed with
RK4 integration and ``pinv-zeta`` (the source report's unconstrained pseudo-inverse) with RK2,
as the targets state; ``--full`` times every allocator with both. Each run is repeated and the
median and worst wall times reported, with the CPU time of the main thread and the per-step
split: ``Controller.step`` (guidance, build, allocate) and the loop without it.

The loop without the controller (actuators, integrator, efficiencies, recorder, events and the
final DataFrame and metrics) is timed on its own by replaying the controller outputs of a
recorded run: the same loop runs over the same states with a controller that only hands back
what the real one returned at each step.
"""

from __future__ import annotations

import copy
import math
import statistics
import time
from collections.abc import Sequence
from typing import Any

import numpy as np

__all__ = ["CLOSED_LOOP_TARGETS", "DEFAULT_RUNS", "LOOP_TARGETS_US", "closed_loop_benchmark",
           "format_closed_loop", "loop_without_controller"]

#: wall-time targets [s] of 60 s at 100 Hz on the project's 2-core machine
CLOSED_LOOP_TARGETS = {("qp", "rk4"): 0.5, ("pinv-zeta", "rk2"): 0.35}

#: targets of the loop without the controller [us per step], by integration method
LOOP_TARGETS_US = {"rk4": 35.0, "rk2": 25.0}

#: (allocator, integration method) timed by default
DEFAULT_RUNS: tuple[tuple[str, str], ...] = (("qp", "rk4"), ("pinv-zeta", "rk2"))

_START = (-4.0, -12.0, 0.0, 0.5, 0.0, 0.0)


def _case():
    from varact.guidance import Circle, FixedHeading, PathFollower
    from varact.plant import StepEfficiency, crab3

    vehicle = crab3().with_efficiency({0: StepEfficiency(time=20.0, value=0.0)})
    follower = PathFollower(Circle((0.0, 0.0), 10.0), vehicle.dynamics, speed=1.0,
                            orientation=FixedHeading(math.pi / 4))
    return vehicle, follower


def _one_run(allocator: str, method: str, duration: float, control_rate: float
             ) -> tuple[float, float, float, float]:
    """``(wall s, build+allocate median us, build+allocate total s, main-thread CPU s)``."""
    from varact.sim.loop import simulate

    vehicle, follower = _case()
    started, cpu = time.perf_counter(), time.thread_time()
    result = simulate(vehicle, None, follower, allocator, initial_state=_START,
                      duration=duration, control_rate=control_rate, method=method,
                      progress=False)
    wall, cpu = time.perf_counter() - started, time.thread_time() - cpu
    alloc = result.timeseries["alloc_time"].to_numpy()
    return wall, float(1e6 * statistics.median(alloc)), float(alloc.sum()), cpu


class _Recording:
    """The real controller, keeping a copy of every output and the step times."""

    def __init__(self, controller: Any) -> None:
        self.controller = controller
        self.follower = controller.follower
        self.allocator_name = controller.allocator_name
        self.outputs: list[Any] = []
        self.step_times: list[float] = []

    def step(self, t: float, state: Any, efficiency: Any) -> Any:
        started = time.perf_counter()
        out = self.controller.step(t, state, efficiency)
        self.step_times.append(time.perf_counter() - started)
        self.outputs.append(copy.deepcopy(out))  # the controller may reuse its buffers
        return out


class _Replay:
    """A controller stand-in that hands back the recorded outputs, one per step."""

    def __init__(self, recording: _Recording) -> None:
        self.follower = recording.follower
        self.allocator_name = recording.allocator_name
        self._next = iter(recording.outputs).__next__

    def step(self, t: float, state: Any, efficiency: Any) -> Any:
        return self._next()


def loop_without_controller(allocator: str = "qp", method: str = "rk4",
                            duration: float = 60.0, control_rate: float = 100.0,
                            repeats: int = 3) -> dict:
    """Time the closed loop of the reference case with the controller's work taken out.

    One run records the controller's outputs; the loop then runs ``repeats`` more times with
    a stand-in that returns them (same states, same events, same recorder work).

    Returns
    -------
    dict
        ``loop_us`` and ``loop_cpu_us``: median wall and main-thread CPU time per step of the
        loop alone [us]; ``step_median_us``: median ``Controller.step`` wall time of the
        recorded run [us]; ``same_states``: whether the replays reproduced its states (they
        must: it is the same loop).
    """
    from varact.control import Controller
    from varact.sim.loop import _run, _step_count
    from varact.sim.metrics import MetricOptions

    vehicle, follower = _case()
    dt = 1.0 / control_rate
    steps = _step_count(duration, dt)
    state = np.array(_START)

    def run(controller):
        return _run(controller, vehicle, state, None, steps, dt, method, 1, MetricOptions(),
                    duration, None, "")

    controller = Controller(vehicle, None, allocator, law=follower, control_rate=control_rate)
    controller.reset(state)
    recording = _Recording(controller)
    recorded = run(recording).timeseries
    walls, cpus, same = [], [], True
    for _ in range(repeats):
        replay = _Replay(recording)
        started, cpu = time.perf_counter(), time.thread_time()
        replayed = run(replay).timeseries
        walls.append(time.perf_counter() - started)
        cpus.append(time.thread_time() - cpu)
        same = same and replayed[["x", "y", "theta_m", "u", "v", "r"]].equals(
            recorded[["x", "y", "theta_m", "u", "v", "r"]])
    count = len(recorded)
    return {"loop_us": 1e6 * statistics.median(walls) / count,
            "loop_cpu_us": 1e6 * statistics.median(cpus) / count,
            "step_median_us": 1e6 * statistics.median(recording.step_times),
            "same_states": same}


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
        allocate per step), ``alloc_share`` (of the wall time), ``cpu_median_s`` (CPU time of
        the main thread), ``target_s`` (None where the issue sets none), and from
        :func:`loop_without_controller`: ``step_median_us``, ``loop_us``, ``loop_cpu_us``,
        ``loop_target_us``.
    """
    rows = []
    _one_run("pinv-zeta", "rk2", 0.5, control_rate)  # imports and first-call costs, untimed
    for name, method in runs:
        results = [_one_run(name, method, duration, control_rate) for _ in range(repeats)]
        walls = [r[0] for r in results]
        steps = round(duration * control_rate)
        median = statistics.median(walls)
        alone = loop_without_controller(name, method, duration, control_rate, repeats)
        rows.append({
            "allocator": name, "method": method, "steps": steps, "wall_median_s": median,
            "wall_max_s": max(walls), "per_step_us": 1e6 * median / steps,
            "alloc_median_us": statistics.median(r[1] for r in results),
            "alloc_share": statistics.median(r[2] / r[0] for r in results),
            "cpu_median_s": statistics.median(r[3] for r in results),
            "target_s": CLOSED_LOOP_TARGETS.get((name, method)),
            "step_median_us": alone["step_median_us"], "loop_us": alone["loop_us"],
            "loop_cpu_us": alone["loop_cpu_us"], "loop_target_us": LOOP_TARGETS_US.get(method),
        })
    return rows


def format_closed_loop(rows: list[dict]) -> str:
    """A Markdown table of :func:`closed_loop_benchmark` rows."""
    lines = ["| allocator | method | steps | wall median s | wall max s | CPU median s "
             "| per step us | Controller.step median us | build+allocate median us "
             "| share of wall | loop without controller us (CPU) | target s "
             "| loop target us |",
             "|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|"]
    for row in rows:
        target = "-" if row["target_s"] is None else f"{row['target_s']:.2f}"
        loop_target = "-" if row["loop_target_us"] is None else f"{row['loop_target_us']:.0f}"
        lines.append(f"| {row['allocator']} | {row['method']} | {row['steps']} | "
                     f"{row['wall_median_s']:.3f} | {row['wall_max_s']:.3f} | "
                     f"{row['cpu_median_s']:.3f} | "
                     f"{row['per_step_us']:.1f} | {row['step_median_us']:.1f} | "
                     f"{row['alloc_median_us']:.1f} | "
                     f"{100 * row['alloc_share']:.0f} % | "
                     f"{row['loop_us']:.1f} ({row['loop_cpu_us']:.1f}) | {target} | "
                     f"{loop_target} |")
    return "\n".join(lines)
