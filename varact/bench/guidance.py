"""Guidance timings of ``varact bench``: each law, and the selector, on recorded states.

Three cases, each a closed-loop trajectory recorded first (100 Hz, ``qp`` with daqp, RK4) and
then replayed through a fresh :class:`~varact.control.Controller`:

- law C with a fixed-heading orientation task: crab3 on a circle of radius 10 m (the
  headline's case);
- law C': the twin propeller on a circle of radius 30 m;
- the vectoring law: the vectored ROV with one antiparallel pair left (rank 2, one force axis,
  no preferential direction) on a circle of radius 10 m;
- law C with orientation while a thruster weakens: crab3 as in the first case, T1's efficiency
  falling linearly from 1 to 0.3 over the run (a new ``d``, so a new ``A``, at every step: the
  selector runs every step and the problem takes the new ``d``).

For each: the guidance part of the step (``StepTimings.guidance``: input checks, law selection,
law evaluation and task objects) and the whole ``controller.step``. Then the selector alone
(:meth:`~varact.guidance.LawSelector.select`, what runs when the efficiencies change) on a ramp
of actuation matrices, each one new. Wall-time medians and 99th percentiles [us]; the CPU time
of the calling thread (median) too.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from time import perf_counter, thread_time
from typing import Any

import numpy as np

from varact.bench.timing import summary

__all__ = ["GuidanceRow", "format_guidance", "guidance_benchmark"]


@dataclass
class GuidanceRow:
    """One timed quantity: median, 99th percentile and CPU median [us]."""

    label: str
    median_us: float
    p99_us: float
    cpu_median_us: float


def _weakening(t: float) -> np.ndarray:
    """crab3's efficiencies with T1 falling from 1 (t = 0) to 0.3 (t = 15 s)."""
    return np.array([1.0 - 0.7 * min(t / 15.0, 1.0), 1.0, 1.0])


def _efficiency(d: Any, t: float) -> np.ndarray:
    return d(t) if callable(d) else d


def _cases() -> list[tuple[str, Any, Any, dict[str, Any], Any, np.ndarray]]:
    """(label, vehicle, path, follower options, efficiencies (or d(t)), initial state)."""
    from varact.guidance import Circle, FixedHeading
    from varact.plant import crab3, twin_propeller, vectored_rov

    return [
        ("law C + orientation (crab3, circle)", crab3(), Circle((0.0, 0.0), 10.0),
         {"orientation": FixedHeading(math.pi / 4)}, np.ones(3),
         np.array([-4.0, -12.0, 0.0, 0.5, 0.0, 0.0])),
        ("law C' (twin_propeller, circle)", twin_propeller(), Circle((0.0, 0.0), 30.0), {},
         np.ones(2), np.array([0.0, -32.0, 0.0, 1.0, 0.0, 0.0])),
        ("law vectoring (vectored_rov, one pair)", vectored_rov(), Circle((0.0, 0.0), 10.0), {},
         np.array([1.0, 0.0, 0.0, 1.0]), np.array([0.0, -11.0, 0.0, 0.3, 0.0, 0.0])),
        ("law C + orientation, T1 weakening (crab3, a new d every step)", crab3(),
         Circle((0.0, 0.0), 10.0), {"orientation": FixedHeading(math.pi / 4)}, _weakening,
         np.array([-4.0, -12.0, 0.0, 0.5, 0.0, 0.0])),
    ]


def _record(vehicle: Any, path: Any, options: dict[str, Any], efficiency: Any,
            state: np.ndarray, steps: int) -> tuple[list[float], list[np.ndarray], set[str]]:
    """States of a closed-loop run (the controller's own forces through the actuator)."""
    from varact.control import Controller
    from varact.guidance import PathFollower
    from varact.plant.integrators import integrate

    follower = PathFollower(path, vehicle.dynamics, **options)
    controller = Controller(vehicle, follower, "qp", control_rate=100.0)
    controller.reset(state)
    times, states, modes = [], [], set()
    previous = np.zeros(vehicle.n_thrusters)
    dt = controller.dt
    for k in range(steps):
        t = k * dt
        times.append(t)
        states.append(state)
        d = _efficiency(efficiency, t)
        out = controller.step(t, state, d)
        modes.add(out.law)
        thrust = vehicle.actuator.apply_checked(out.forces, previous, dt, d).thrust
        state = integrate(lambda time, x, f=thrust: vehicle.derivative(time, x, f), t, state, dt)
        previous = thrust
    return times, states, modes


def _replay(vehicle: Any, path: Any, options: dict[str, Any], efficiency: Any,
            times: list[float], states: list[np.ndarray]) -> np.ndarray:
    """Per step: guidance wall time, step wall time, step CPU time [us], shape (steps, 3)."""
    from varact.control import Controller
    from varact.guidance import PathFollower

    follower = PathFollower(path, vehicle.dynamics, **options)
    controller = Controller(vehicle, follower, "qp", control_rate=100.0)
    controller.reset(states[0])
    out = np.empty((len(states), 3))
    ds = [_efficiency(efficiency, t) for t in times]
    for k, (t, state) in enumerate(zip(times, states, strict=True)):
        d = ds[k]
        start, cpu = perf_counter(), thread_time()
        result = controller.step(t, state, d)
        out[k] = result.timings.guidance, perf_counter() - start, thread_time() - cpu
    return 1e6 * out


def _selector_ramp(count: int) -> tuple[list[np.ndarray], np.ndarray, np.ndarray]:
    """crab3's actuation with T1 ramping from 1 to 0: a new matrix at every call."""
    from varact.plant import crab3

    vehicle = crab3()
    ramp = np.linspace(1.0, 0.0, count)
    matrices = [vehicle.geometry * np.array([value, 1.0, 1.0]) for value in ramp]
    return matrices, vehicle.lower, vehicle.upper


def guidance_benchmark(steps: int = 1500, rounds: int = 3) -> list[GuidanceRow]:
    """Time the rows of the module docstring (rounds interleaved, samples pooled)."""
    from varact.guidance import LawSelector

    cases = [(label, vehicle, path, options, d, *_record(vehicle, path, options, d, state,
                                                         steps))
             for label, vehicle, path, options, d, state in _cases()]
    matrices, lower, upper = _selector_ramp(steps)
    samples: dict[str, list[np.ndarray]] = {}
    for _ in range(rounds):
        for label, vehicle, path, options, d, times, states, _modes in cases:
            samples.setdefault(label, []).append(_replay(vehicle, path, options, d, times,
                                                         states))
        selector = LawSelector()
        timed = np.empty((len(matrices), 2))
        for k, A in enumerate(matrices):
            start, cpu = perf_counter(), thread_time()
            selector.select(0.01 * k, A, lower, upper, 2.0)
            timed[k] = perf_counter() - start, thread_time() - cpu
        samples.setdefault("selector", []).append(1e6 * timed)
    rows = []
    for label, *_rest, modes in cases:
        pooled = np.concatenate(samples[label])
        law = ", ".join(sorted(modes))
        rows.append(GuidanceRow(f"{label}: guidance [{law}]", *summary(pooled[:, 0]),
                                float("nan")))
        rows.append(GuidanceRow(f"{label}: controller.step", *summary(pooled[:, 1]),
                                float(np.median(pooled[:, 2]))))
    pooled = np.concatenate(samples["selector"])
    rows.append(GuidanceRow("LawSelector.select, a new A each call (crab3, T1 ramp)",
                            *summary(pooled[:, 0]), float(np.median(pooled[:, 1]))))
    return rows


def format_guidance(rows: list[GuidanceRow]) -> str:
    """Markdown table of the guidance rows."""
    lines = ["| what | median us | p99 us | CPU median us |", "|---|---:|---:|---:|"]
    for row in rows:
        cpu = "-" if math.isnan(row.cpu_median_us) else f"{row.cpu_median_us:.1f}"
        lines.append(f"| {row.label} | {row.median_us:.1f} | {row.p99_us:.1f} | {cpu} |")
    return "\n".join(lines)


if __name__ == "__main__":  # pragma: no cover - a quick way to run this table alone
    print(format_guidance(guidance_benchmark()))
