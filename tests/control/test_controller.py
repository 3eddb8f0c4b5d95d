"""The Controller on its own: outputs against the dynamics, state, pickling, bad input."""

from __future__ import annotations

import math
import pickle

import numpy as np
import pytest

from varact.allocation import Allocator
from varact.control import Controller
from varact.errors import ValidationError
from varact.guidance import Circle, FixedHeading, PathFollower
from varact.plant import crab3, twin_propeller
from varact.plant.integrators import integrate

START = np.array([-4.0, -12.0, 0.0, 0.5, 0.0, 0.0])


def _controller(allocator="qp", vehicle=None, **options):
    vehicle = vehicle or crab3()
    follower = PathFollower(Circle((0.0, 0.0), 10.0), vehicle.dynamics, speed=1.0,
                            orientation=FixedHeading(math.pi / 4))
    return Controller(vehicle, follower, allocator, **options), vehicle


def _closed_loop(controller, vehicle, steps, state=START, d=None, t0=0.0):
    """Run ``steps`` control steps against the plant; return the commands and the state."""
    d = np.ones(vehicle.n_thrusters) if d is None else d
    commands = []
    dt = controller.dt
    for k in range(steps):
        t = t0 + k * dt
        out = controller.step(t, state, d)
        commands.append(out.forces)
        held = vehicle.actuator.apply(out.forces, efficiency=d).thrust
        state = integrate(lambda time, x, f=held: vehicle.derivative(time, x, f, d), t, state,
                          dt)
    return np.array(commands), state


@pytest.mark.parametrize("allocator", ["qp", "hqp", "wls", "pinv-zeta"])
def test_achieved_task_values_are_the_accelerations_of_the_commanded_forces(allocator):
    controller, vehicle = _controller(allocator, records=True)
    d = np.array([1.0, 0.6, 0.9])
    out = controller.step(0.0, START, d)
    # body accelerations from the dynamics, independently of the allocation problem
    tau = vehicle.geometry @ (d * out.forces)
    nu_dot = vehicle.dynamics.accelerations(START, tau)
    for task in out.stack.tasks:
        rows = out.tasks.rows[out.tasks.names.index(task.name)]
        np.testing.assert_allclose(out.tasks.achieved[rows], task.S @ nu_dot, rtol=1e-10,
                                   atol=1e-12)
        np.testing.assert_array_equal(out.tasks.target[rows], task.target)
        residual = task.S @ nu_dot - task.target
        i = out.tasks.names.index(task.name)
        assert out.tasks.residual_norms[i] == pytest.approx(np.linalg.norm(residual), abs=1e-10)
    assert out.law == "C+orientation" and out.law_changed and not out.fallback
    assert out.status in ("optimal", "task_infeasible")  # the rate limits bind at start
    assert out.result.forces is out.forces or np.array_equal(out.result.forces, out.forces)
    assert out.timings.total >= out.timings.guidance + out.timings.allocation > 0


def test_records_only_change_what_is_returned():
    fast, vehicle = _controller()
    full, _ = _controller(records=True)
    a, _ = _closed_loop(fast, vehicle, 200)
    b, _ = _closed_loop(full, vehicle, 200)
    np.testing.assert_allclose(a, b, rtol=0, atol=1e-12)
    out = fast.step(2.0, START, np.ones(3))
    assert out.problem is None and out.result is None and out.stack is None


def test_the_target_advances_by_one_period_at_its_own_rate():
    controller, _ = _controller()
    out = controller.step(0.0, START, np.ones(3))
    s0 = out.errors.s
    assert controller.s == pytest.approx(s0 + controller.dt * out.errors.s_dot, rel=1e-14)


@pytest.mark.parametrize("allocator", ["qp", "hqp", "wls"])
def test_pickled_controller_continues_with_the_same_forces(allocator):
    controller, vehicle = _controller(allocator)
    _, state = _closed_loop(controller, vehicle, 150)
    restored = pickle.loads(pickle.dumps(controller))
    assert restored.s == controller.s
    a, _ = _closed_loop(controller, vehicle, 150, state, t0=1.5)
    b, _ = _closed_loop(restored, vehicle, 150, state, t0=1.5)
    # the restored solver starts cold: the same optimum, to solver round-off
    np.testing.assert_allclose(a, b, rtol=0, atol=1e-9 * np.abs(a).max())


def test_reset_reproduces_a_run_and_controllers_do_not_share_state():
    controller, vehicle = _controller()
    first, _ = _closed_loop(controller, vehicle, 120)
    controller.reset()
    again, _ = _closed_loop(controller, vehicle, 120)
    np.testing.assert_allclose(first, again, rtol=0, atol=1e-12)
    # two controllers stepped alternately behave as each one alone
    one, _ = _controller()
    two, _ = _controller()
    state_one, state_two = START.copy(), START + [0.5, 0.3, 0.1, 0, 0, 0]
    alone, _ = _closed_loop(_controller()[0], vehicle, 1, state_two)
    one.step(0.0, state_one, np.ones(3))
    together = two.step(0.0, state_two, np.ones(3)).forces
    np.testing.assert_allclose(together, alone[0], rtol=0, atol=1e-12)


def test_rank_one_actuation_falls_back_to_the_safe_stop():
    # one propeller left: nothing can be steered, so mode "none" slows the vehicle down (the
    # commanded forces never speed it up) and holds the heading as far as it can
    vehicle = twin_propeller()
    controller = Controller(vehicle, Circle((0.0, 0.0), 10.0), "qp")
    d = np.array([1.0, 0.0])
    out = controller.step(0.0, START, d)
    assert out.law == "none" and np.isfinite(out.forces).all()
    assert "slow-down" in out.tasks.names
    for k in range(1, 21):  # ramping within the rate limits, the surge never accelerates
        rates = vehicle.derivative(0.0, START, out.forces, d)
        assert rates[3] < 0.0
        out = controller.step(0.01 * k, START, d)
    assert out.forces[1] == 0.0  # the lost propeller is not commanded


def test_bad_inputs_are_refused_with_the_parameter_named():
    controller, _ = _controller()
    with pytest.raises(ValidationError, match="state"):
        controller.step(0.0, [0.0, 1.0, math.nan, 0, 0, 0], np.ones(3))
    with pytest.raises(ValidationError, match="state"):
        controller.step(0.0, [0.0, 1.0], np.ones(3))
    with pytest.raises(ValidationError, match=r"efficiency_estimate\[1\]"):
        controller.step(0.0, START, [1.0, 1.2, 1.0])
    with pytest.raises(ValidationError, match="efficiency_estimate"):
        controller.step(0.0, START, [1.0, 1.0])
    vehicle = crab3()
    with pytest.raises(ValidationError, match="control_rate"):
        Controller(vehicle, Circle((0.0, 0.0), 10.0), control_rate=0.0)
    with pytest.raises(ValidationError, match="allocator"):
        Controller(vehicle, Circle((0.0, 0.0), 10.0), allocator=object())
    with pytest.raises(ValidationError, match="vehicle"):
        Controller(object(), Circle((0.0, 0.0), 10.0))
    with pytest.raises(ValidationError, match="guidance"):
        Controller(vehicle, "circle")


class _Doubling(Allocator):
    """A third-party allocator (not a varact one): least squares, forces returned bare."""

    name = "lsq-third-party"
    respects_limits = False

    def solve(self, problem):
        return np.linalg.lstsq(problem.G, problem.target, rcond=None)[0]


def test_third_party_allocator_takes_the_plain_path():
    vehicle = crab3(f_max=100.0)
    controller = Controller(vehicle, Circle((0.0, 0.0), 10.0), _Doubling(), records=True)
    out = controller.step(0.0, START, np.ones(3))
    problem = out.problem
    np.testing.assert_allclose(problem.G @ out.forces, problem.target, atol=1e-9)
    assert out.status == "optimal" and not out.fallback


def test_reset_places_the_target_and_the_rate_window():
    controller, vehicle = _controller()
    controller.reset(s=3.0, previous_command=[1.0, -1.0, 0.5])
    out = controller.step(0.0, START, np.ones(3))
    assert out.errors.s == 3.0
    step = vehicle.rate_limits * controller.dt  # 20 N/s over 10 ms
    assert (np.abs(out.forces - [1.0, -1.0, 0.5]) <= step + 1e-12).all()
    controller.reset(START)
    out = controller.step(0.0, START, np.ones(3))
    assert out.errors.s == pytest.approx(controller.follower.target.start(START))
    assert (np.abs(out.forces) <= step + 1e-12).all()


def test_registered_plain_function_gets_a_fresh_problem_every_step():
    from varact import allocation

    seen = []

    def keeps_problems(problem):  # a third-party function that keeps what it is given
        seen.append(problem)
        return np.zeros(problem.n)

    allocation.register("keeps-problems-test", lambda: keeps_problems, replace=True)
    try:
        controller = Controller(crab3(), Circle((0.0, 0.0), 10.0), "keeps-problems-test")
        controller.step(0.0, START, np.ones(3))
        controller.step(0.01, START, np.ones(3))
    finally:
        allocation.unregister("keeps-problems-test")
    assert len(seen) == 2 and seen[0] is not seen[1]
    assert not np.array_equal(seen[0].target, seen[1].target)  # the first was not overwritten


def test_set_memory_moves_the_target_and_the_rate_window_and_keeps_the_law():
    controller, vehicle = _controller()
    controller.step(0.0, START, np.ones(3))
    law = controller.follower.mode
    controller.set_memory(3.0, [1.0, -1.0, 0.5])
    assert controller.s == 3.0 and controller.follower.mode == law
    np.testing.assert_array_equal(controller.previous_command, [1.0, -1.0, 0.5])
    out = controller.step(0.01, START, np.ones(3))
    assert out.errors.s == 3.0 and not out.law_changed
    step = vehicle.rate_limits * controller.dt
    assert (np.abs(out.forces - [1.0, -1.0, 0.5]) <= step + 1e-12).all()
    # the same step as a controller reset to that memory (no warm start matters for daqp)
    fresh, _ = _controller()
    fresh.step(0.0, START, np.ones(3))
    fresh.reset(s=3.0, previous_command=[1.0, -1.0, 0.5])
    np.testing.assert_allclose(fresh.step(0.01, START, np.ones(3)).forces, out.forces,
                               rtol=0, atol=1e-9)
    for bad, name in (((math.nan, [0.0, 0.0, 0.0]), "s"),
                      ((1.0, [0.0, 0.0]), "previous_command"),
                      ((1.0, [0.0, math.inf, 0.0]), "previous_command")):
        with pytest.raises(ValidationError, match=name):
            controller.set_memory(*bad)
