"""Drive varact's Controller from your own loop, against a plant it knows nothing about.

The plant below is written here, independently of ``varact.plant``: a three-thruster "crab"
that is 10 % heavier than the controller's model and has linear drag the model ignores, with
its own thruster saturation and slew limits, integrated with its own fixed-step RK4 at 1 kHz.
Half-way through, its second thruster drops to 40 % and the loop tells the controller (as a
fault detector would). The loop runs at a fixed wall-clock rate (default 50 Hz): every period it
reads the plant, calls ``controller.step``, sends the command, advances the plant by one period
and sleeps until the next deadline. At the end it reports deadline misses, percentiles of the
step time and how well the path was followed.

    python examples/own_loop.py                 # 20 s at 50 Hz, in real time
    python examples/own_loop.py --quick         # 3 s (what the test suite runs)
    python examples/own_loop.py --rate 100 --duration 30

Only ``varact.control.Controller`` is needed at run time; the vehicle description
(``crab3()``) tells the controller the thruster geometry, limits and the inertia it assumes.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time

import numpy as np

from varact.control import Controller
from varact.guidance import Circle, FixedHeading, PathFollower
from varact.plant import crab3


class CrabPlant:
    """A planar three-thruster vehicle (the "real" one): rigid body, linear drag, thrusters.

    State ``[x, y, theta, u, v, r]``; thrusters push tangentially on a unit circle at bearings
    0, 120 and -120 degrees (clockwise), saturate at +-``f_max`` N and slew at most ``slew`` N/s.
    """

    def __init__(self, mass=1.1, inertia=1.1, drag=0.05, f_max=2.0, slew=20.0, step=1e-3):
        self.m, self.J, self.drag = mass, inertia, drag
        self.f_max, self.slew, self.h = f_max, slew, step
        bearings = np.array([0.0, 2 * math.pi / 3, -2 * math.pi / 3])
        # clockwise tangential push at (cos b, sin b): direction (sin b, -cos b), arm 1 m
        self.B = np.vstack([np.sin(bearings), -np.cos(bearings), -np.ones(3)])
        self.health = np.ones(3)
        self.thrust = np.zeros(3)
        self.state = np.zeros(6)

    def _rates(self, x, tau):
        _, _, theta, u, v, r = x
        c, s = math.cos(theta), math.sin(theta)
        return np.array([
            c * u - s * v, s * u + c * v, r,
            (tau[0] - self.drag * u) / self.m + r * v,
            (tau[1] - self.drag * v) / self.m - r * u,
            (tau[2] - self.drag * r) / self.J,
        ])

    def advance(self, command, period):
        """Apply ``command`` [N] for ``period`` [s] (slew-limited, saturated)."""
        target = np.clip(command, -self.f_max, self.f_max)
        for _ in range(max(1, round(period / self.h))):
            step = np.clip(target - self.thrust, -self.slew * self.h, self.slew * self.h)
            self.thrust = self.thrust + step
            tau = self.B @ (self.health * self.thrust)
            x, h = self.state, self.h
            k1 = self._rates(x, tau)
            k2 = self._rates(x + 0.5 * h * k1, tau)
            k3 = self._rates(x + 0.5 * h * k2, tau)
            k4 = self._rates(x + h * k3, tau)
            self.state = x + h / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)


def run(rate: float = 50.0, duration: float = 20.0, realtime: bool = True) -> dict:
    """Run the loop; returns the report (also printed by :func:`main`)."""
    model = crab3()  # what the controller believes: geometry, limits, m = J = 1, no drag
    path = Circle((0.0, 0.0), 5.0)
    follower = PathFollower(path, model.dynamics, speed=0.5, orientation=FixedHeading(0.0))
    controller = Controller(model, follower, "qp", control_rate=rate)
    plant = CrabPlant()
    plant.state = np.array([0.0, -6.0, 0.3, 0.0, 0.0, 0.0])
    controller.reset(plant.state)
    period = 1.0 / rate
    steps = round(duration * rate)
    fault_step = steps // 2
    believed = np.ones(3)
    step_times = np.empty(steps)
    lateness = np.empty(steps)
    misses = 0
    y1 = np.empty(steps)
    laws = []
    start = time.perf_counter()
    for k in range(steps):
        deadline = start + (k + 1) * period
        if k == fault_step:  # thruster 2 weakens; a fault detector reports it
            plant.health[1] = 0.4
            believed = plant.health.copy()
        measured = plant.state.copy()  # the "sensor"
        t0 = time.perf_counter()
        out = controller.step(k * period, measured, believed)
        step_times[k] = time.perf_counter() - t0
        y1[k] = out.errors.y1
        laws.append(out.law)
        plant.advance(out.forces, period)  # the "actuators" and the world
        now = time.perf_counter()
        lateness[k] = now - deadline
        if now > deadline:
            misses += 1
        if realtime and now < deadline:
            time.sleep(deadline - now)
    micro = 1e6 * step_times
    return {
        "rate_hz": rate, "steps": steps, "deadline_misses": misses,
        "step_us": {q: float(np.percentile(micro, p)) for q, p in
                    (("p50", 50), ("p90", 90), ("p99", 99), ("max", 100))},
        "lateness_ms_max": float(1e3 * lateness.max()),
        "abs_y1_start_m": float(abs(y1[0])),
        "abs_y1_before_fault_m": float(abs(y1[fault_step - 1])),
        "abs_y1_end_m": float(abs(y1[-1])),
        "abs_y1_max_after_fault_m": float(np.abs(y1[fault_step:]).max()),
        "laws": sorted(set(laws)),
        "wall_s": time.perf_counter() - start,
    }


def main(argv: list[str] | None = None) -> int:
    """Parse the options, run, print the report."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--rate", type=float, default=50.0, help="control rate [Hz] (50)")
    parser.add_argument("--duration", type=float, default=20.0, help="run length [s] (20)")
    parser.add_argument("--quick", action="store_true", help="3 s only (the CI run)")
    parser.add_argument("--as-fast-as-possible", action="store_true",
                        help="do not sleep between steps (no real-time pacing)")
    parser.add_argument("--json", action="store_true", help="print the report as JSON")
    args = parser.parse_args(argv)
    duration = 3.0 if args.quick else args.duration
    report = run(args.rate, duration, realtime=not args.as_fast_as_possible)
    if args.json:
        print(json.dumps(report))
        return 0
    s = report["step_us"]
    late = report["lateness_ms_max"]
    margin = f"worst lateness {late:.2f} ms" if late > 0 else \
        f"every period's work done at least {-late:.2f} ms before its deadline"
    print(f"{report['steps']} steps at {report['rate_hz']:g} Hz in {report['wall_s']:.2f} s; "
          f"deadline misses: {report['deadline_misses']} ({margin})")
    print(f"controller.step: p50 {s['p50']:.0f} us, p90 {s['p90']:.0f} us, "
          f"p99 {s['p99']:.0f} us, max {s['max']:.0f} us")
    print(f"|y1|: start {report['abs_y1_start_m']:.3f} m, before the fault "
          f"{report['abs_y1_before_fault_m']:.3f} m, end {report['abs_y1_end_m']:.3f} m "
          f"(laws {', '.join(report['laws'])})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
