"""The recorded time series is what each control step produced, written out step by step.

The loop fills preallocated arrays and builds the DataFrame once at the end; here the same run
is driven through a controller that keeps a copy of every output, and each column is compared,
bit for bit, with the value computed straight from those outputs: the state handed to the
controller, the errors and guidance info, the commands, the actuator's thrust
(``ActuatorModel.apply_checked`` from the previous thrust), the efficiencies, and per task the
targets, achieved values and residual norms, across a law switch (thruster T1 lost at 2 s).
"""

from __future__ import annotations

import copy
import math

import numpy as np

from varact.control import Controller
from varact.guidance import Circle, FixedHeading, PathFollower, wrap_angle
from varact.plant import StepEfficiency, crab3
from varact.sim import columns as col
from varact.sim.loop import _run, _step_count
from varact.sim.metrics import MetricOptions


class KeepingController:
    """The real controller, keeping the state it was given and a copy of its output."""

    def __init__(self, controller):
        self.controller = controller
        self.follower = controller.follower
        self.allocator_name = controller.allocator_name
        self.steps = []

    def step(self, t, state, efficiency):
        out = self.controller.step(t, state, efficiency)
        self.steps.append((t, state.copy(), np.array(efficiency), copy.deepcopy(out)))
        return out


def test_every_column_is_the_step_by_step_value():
    vehicle = crab3(dead_zone=0.05).with_efficiency({0: StepEfficiency(time=2.0, value=0.0)})
    follower = PathFollower(Circle((0.0, 0.0), 3.0), vehicle.dynamics, speed=1.0,
                            orientation=FixedHeading(math.pi / 4))
    dt, duration = 0.01, 4.0
    controller = Controller(vehicle, None, "qp", law=follower, control_rate=1.0 / dt)
    start = np.array([-1.0, -4.0, 0.0, 0.5, 0.0, 0.0])
    controller.reset(start)
    keeping = KeepingController(controller)
    frame = _run(keeping, vehicle, start, None, _step_count(duration, dt), dt, "rk4", 1,
                 MetricOptions(), duration, None, "").timeseries
    steps = keeping.steps
    assert len(frame) == len(steps) == 400
    laws = {out.law for _, _, _, out in steps}
    assert {"C+orientation", "C"} <= laws  # the task layout changes during the run
    n = vehicle.n_thrusters
    previous = np.zeros(n)
    series = {name: frame[name].tolist() for name in frame.columns}
    for k, (t, state, d, out) in enumerate(steps):
        row = {name: values[k] for name, values in series.items()}
        assert row["t"] == k * dt and t == k * dt
        assert [row[name] for name in col.STATE_COLUMNS] == state.tolist()
        errors = out.errors
        assert [row[name] for name in ("nu", "beta", "s", "s1", "y1", "psi")] == \
            [errors.nu, errors.beta, errors.s, errors.s1, errors.y1, errors.psi]
        assert row["delta"] == out.info["delta"]
        theta_d = out.info.get("theta_d")
        if theta_d is None:
            assert math.isnan(row["orientation_error"])
        else:
            assert row["orientation_error"] == wrap_angle(theta_d - state[2])
        assert row["law"] == out.law and row["alloc_status"] == out.status
        assert row["alloc_time"] == out.timings.allocation
        assert bool(row["alloc_fallback"]) == out.fallback
        thrust = vehicle.actuator.apply_checked(out.forces, previous, dt, d).thrust
        assert [row[col.command_column(i)] for i in range(n)] == out.forces.tolist()
        assert [row[col.thrust_column(i)] for i in range(n)] == thrust.tolist()
        assert [row[col.efficiency_column(i)] for i in range(n)] == \
            vehicle.efficiency(t).tolist()
        assert [row[col.estimate_column(i)] for i in range(n)] == d.tolist()
        saturated = (out.forces >= vehicle.upper - 1e-9 * np.abs(vehicle.upper)) | \
            (out.forces <= vehicle.lower + 1e-9 * np.abs(vehicle.lower))
        assert [bool(row[col.saturated_column(i)]) for i in range(n)] == saturated.tolist()
        tasks = out.tasks
        for name, rows in zip(tasks.names, tasks.rows, strict=True):
            target, residual = tasks.target[rows], tasks.residuals[rows]
            for i in range(target.size):
                assert row[col.target_column(name, i)] == target[i]
                assert row[col.achieved_column(name, i)] == target[i] + residual[i]
            assert row[col.residual_column(name)] == math.sqrt(float((residual ** 2).sum()))
        for name in {name for _, _, _, o in steps for name in o.tasks.names} - set(tasks.names):
            assert math.isnan(row[col.target_column(name, 0)])  # a task of another law
        previous = thrust
