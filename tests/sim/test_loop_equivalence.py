"""``simulate`` on the Controller reproduces the plain composition of the building blocks.

The reference below is the closed loop as it was written before the controller existed
(guidance task stack -> ProblemBuilder.build -> Allocator.allocate -> actuator -> RK
integration -> target advance), kept here in its plain form, with full objects built at every
step and no fast path. Both loops use the same library components, so the comparison isolates
what the Controller and the thin ``simulate`` loop change: nothing beyond round-off.
Every bundled scenario (``varact/scenarios/*.toml`` and the library) is compared, over its first
``HORIZON`` seconds (faults included where they happen earlier).
"""

from __future__ import annotations

from importlib import resources

import numpy as np
import pytest

from varact import allocation
from varact.allocation import ProblemBuilder
from varact.plant.integrators import integrate
from varact.sim import columns as col
from varact.sim.scenario import load_scenario

HORIZON = 25.0  # s of every scenario


def _scenario_files():
    root = resources.files("varact") / "scenarios"
    files = sorted(p for p in root.iterdir()
                   if p.name.endswith(".toml") and p.name != "schema.toml")
    files += sorted(p for p in (root / "library").iterdir() if p.name.endswith(".toml"))
    return files


def reference_loop(scenario, duration):
    """The closed loop composed by hand: states, commands and task targets per step."""
    vehicle = scenario.vehicle
    model = scenario.controller_dynamics  # the plant's, or the known-current model
    # feedforward = "estimate": the model in the observer's estimated current
    observer = scenario.environment.controller_options().get("current_observer")
    if observer is not None:
        model = observer.bind(model)
    follower = scenario.guidance(model)
    allocator = allocation.get(scenario.allocator, **scenario.allocator_options)
    allocator.reset()
    dt = 1.0 / scenario.control_rate
    substeps = 1 if scenario.integration_step is None else round(dt / scenario.integration_step)
    steps = max(1, round(duration / dt))
    state = np.asarray(scenario.initial_state, dtype=float)
    follower.reset(vehicle.measured_state(0.0, state), scenario.initial_s)
    n = vehicle.n_thrusters
    finite_rates = np.isfinite(vehicle.rate_limits).any()
    builder = ProblemBuilder(vehicle.lower, vehicle.upper, M_inv=model.M_inv,
                             dead_zones=vehicle.dead_zones,
                             rate_limits=vehicle.rate_limits if finite_rates else None,
                             dt=dt if finite_rates else None, effort=scenario.effort,
                             effort_linear=scenario.effort_linear)
    previous_command = np.zeros(n)
    previous_thrust = np.zeros(n)
    previous_A = None
    states, commands, targets = [], [], []
    for k in range(steps):
        t = k * dt
        d_true = vehicle.efficiency(t, state)
        seen = vehicle.measured_state(t, state)  # what the controller reads (state noise)
        d_est = d_true if scenario.estimate is None else scenario.estimate(t, seen)
        if observer is not None:  # the last command, with the A it was allocated with
            observer.update(t, seen, previous_command, previous_A)
        A = previous_A = vehicle.geometry * d_est
        stack = follower.tasks(t, seen, A, vehicle.lower, vehicle.upper)
        if len(stack):
            problem = builder.build(stack, model.bias(seen), A, previous_command, d_est)
            command = allocator.allocate(problem).forces
        else:
            step = vehicle.rate_limits * dt
            command = np.clip(np.zeros(n), previous_command - step, previous_command + step)
        thrust = vehicle.actuator.apply_checked(command, previous_thrust, dt, d_true).thrust
        states.append(state)
        commands.append(command)
        targets.append({task.name: task.target for task in stack.tasks})
        if stack.finished:
            break
        state_before = seen
        state = integrate(lambda time, x, held=thrust: vehicle.derivative(time, x, held), t,
                          state, dt, method=scenario.method, substeps=substeps)
        previous_command, previous_thrust = command, thrust
        follower.advance(state_before, dt, stack.errors.s_dot)
        if not np.isfinite(state).all():
            break
    return np.array(states), np.array(commands), targets


@pytest.mark.slow
@pytest.mark.parametrize("path", _scenario_files(), ids=lambda p: p.name[:-5])
def test_simulate_matches_the_reference_loop(path):
    scenario = load_scenario(path)
    duration = min(scenario.duration, HORIZON)
    states, commands, targets = reference_loop(scenario, duration)
    frame = scenario.run(progress=False, duration=duration).timeseries
    assert len(frame) == len(states)
    got_states = frame[list(col.STATE_COLUMNS)].to_numpy()
    n = scenario.vehicle.n_thrusters
    got_commands = frame[[col.command_column(i) for i in range(n)]].to_numpy()
    scale = max(1.0, np.abs(states).max())
    force_scale = max(1.0, np.abs(commands).max())
    assert np.abs(got_states - states).max() <= 1e-8 * scale
    assert np.abs(got_commands - commands).max() <= 1e-8 * force_scale
    for name in {name for step in targets for name in step}:
        want = np.array([step[name][0] if name in step else np.nan for step in targets])
        got = frame[col.target_column(name, 0)].to_numpy()
        np.testing.assert_allclose(got, want, rtol=1e-8, atol=1e-8 * np.nanmax(np.abs(want)))
