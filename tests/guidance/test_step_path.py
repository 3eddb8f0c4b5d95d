"""The controller's per-step guidance path against independent evaluations on recorded states.

The step path evaluates the laws from checked floats with the Frenet arithmetic written out,
reuses the law decision while the controller's actuation matrix is the same object, and builds
the task objects without re-validating them. Here its tasks are compared with a straightforward
numpy evaluation of law C's equations (rotation matrices, an independent angle wrap), law C'
with the model's accelerations checked against a linear solve and central differences, and
the public (validating) follower on the same states.
"""

import math

import numpy as np
import pytest

from varact.control import Controller
from varact.guidance import Circle, FixedHeading, PathFollower
from varact.guidance.law_c_prime import ForwardTurnModel
from varact.plant import crab3, twin_propeller, vectored_rov
from varact.plant.integrators import integrate

from .ramp_study import twin_with_bow

CRAB = (crab3, Circle((0.0, 0.0), 10.0), {"orientation": FixedHeading(math.pi / 4)},
        np.ones(3), np.array([-4.0, -12.0, 0.0, 0.5, 0.0, 0.0]))
TWIN = (twin_propeller, Circle((0.0, 0.0), 30.0), {}, np.ones(2),
        np.array([0.0, -32.0, 0.0, 1.0, 0.0, 0.0]))
BOW = (twin_with_bow, Circle((0.0, 0.0), 30.0), {"speed": 1.5}, np.array([1.0, 1.0, 0.2]),
       np.array([30.0, 0.0, math.pi / 2, 1.5, 0.0, 0.0]))
ROV = (vectored_rov, Circle((0.0, 0.0), 10.0), {}, np.array([1.0, 0.0, 0.0, 1.0]),
       np.array([0.0, -11.0, 0.0, 0.3, 0.0, 0.0]))


def _closed_loop(case, steps=300):
    """Times, states, targets' arc lengths and the controller's stacks of a closed loop."""
    make, path, options, d, state = case
    vehicle = make()
    controller = Controller(vehicle, PathFollower(path, vehicle.dynamics, **options), "qp",
                            records=True)
    controller.reset(state)
    times, states, arcs, stacks = [], [], [], []
    previous = np.zeros(vehicle.n_thrusters)
    for k in range(steps):
        t = k * controller.dt
        times.append(t)
        states.append(state)
        arcs.append(controller.s)
        out = controller.step(t, state, d)
        stacks.append(out.stack)
        thrust = vehicle.actuator.apply_checked(out.forces, previous, controller.dt, d).thrust
        state = integrate(lambda time, x, f=thrust: vehicle.derivative(time, x, f), t, state,
                          controller.dt)
        previous = thrust
    return vehicle, controller, times, states, arcs, stacks


def _wrap(angle):
    return float(np.angle(np.exp(1j * angle)))


def _law_c_reference(follower, t, state, s):
    """Law C with orientation from its equations, in numpy: {name: (S row, target)}."""
    law = follower.law_c
    x, y, theta, u, v, r = state
    point = follower.target.path.evaluate(s)
    rotation = np.array([[math.cos(point.heading), -math.sin(point.heading)],
                         [math.sin(point.heading), math.cos(point.heading)]])
    s1, y1 = rotation.T @ (np.array([x, y]) - np.array([point.x, point.y]))
    nu = float(np.linalg.norm([u, v]))
    beta = math.atan2(v, u)
    psi = _wrap(theta + beta - point.heading)
    s_dot = nu * math.cos(psi) + follower.target.k_s * s1
    y1_dot = nu * math.sin(psi) - point.curvature * s_dot * s1
    theta_a, k_delta = law.approach.theta_a, law.approach.k_delta
    delta = -theta_a * math.tanh(k_delta * y1)
    delta_dot = -theta_a * k_delta / math.cosh(k_delta * y1) ** 2 * y1_dot
    nu_ref = law.speed(t)[0]
    beta_dot = delta_dot + law.k_psi * _wrap(delta - psi) - r + point.curvature * s_dot
    heading = law.orientation.heading
    return {
        "speed": (np.array([math.cos(beta), math.sin(beta), 0.0]), law.k_nu * (nu_ref - nu)),
        "course": (np.array([-math.sin(beta), math.cos(beta), 0.0]), nu * beta_dot),
        "orientation": (np.array([0.0, 0.0, 1.0]),
                        law.k1 * (0.0 - r) + law.k0 * _wrap(heading - theta)),
    }


def test_law_c_step_tasks_match_the_equations_on_a_recorded_run():
    vehicle, controller, times, states, arcs, stacks = _closed_loop(CRAB)
    follower = controller.follower
    assert {stack.law for stack in stacks} == {"C"}
    for t, state, s, stack in zip(times, states, arcs, stacks, strict=True):
        reference = _law_c_reference(follower, t, state, s)
        assert stack.names == ("speed", "course", "orientation")
        for task in stack:
            row, target = reference[task.name]
            np.testing.assert_allclose(task.S[0], row, rtol=1e-12, atol=1e-14)
            assert task.target[0] == pytest.approx(target, rel=1e-11, abs=1e-12)
            assert task.S.shape == (1, 3) and task.target.shape == (1,)


@pytest.mark.parametrize(("case", "law"), [(CRAB, "C"), (TWIN, "C'"), (ROV, "vectoring"),
                                           (BOW, "unified")],
                         ids=["C", "C'", "vectoring", "unified"])
def test_step_path_equals_the_validating_follower(case, law):
    """Same tasks (bit for bit) as the public follower given the states as plain lists."""
    vehicle, controller, times, states, arcs, stacks = _closed_loop(case)
    assert {stack.law for stack in stacks} == {law}
    make, path, options, d, _ = case
    public = PathFollower(path, vehicle.dynamics, **options)
    public.reset(states[0])
    A = vehicle.geometry * d
    for t, state, s, stack in zip(times, states, arcs, stacks, strict=True):
        public.s = s
        expected = public.tasks(t, list(state), A.tolist(), list(vehicle.lower),
                                list(vehicle.upper))
        assert stack.names == expected.names
        assert expected.law == stack.law
        for task, other in zip(stack, expected, strict=True):
            assert np.array_equal(task.S, other.S)
            assert np.array_equal(task.target, other.target)
            assert task.priority == other.priority and task.weight == other.weight
        assert stack.errors == expected.errors
        assert stack.info == expected.info


def test_c_prime_accelerations_solve_the_model_and_their_rates_match_central_differences():
    """``nu_dot = nu_dot_0 + nu_dot_1 r_dot`` solves ``E nu_dot = (a, r_dot, -w.n)``, and
    ``uv_dd_0 + uv_dd_1 r_dot`` is its time derivative along the motion."""
    vehicle, _, _, states, _, _ = _closed_loop(TWIN, steps=120)
    dynamics = vehicle.dynamics
    model = ForwardTurnModel(dynamics, 0.0)
    M = np.asarray(dynamics.M)
    E = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], model.w @ M])
    forward, jerk, r_dot, h = 0.3, -0.7, 0.25, 1e-6

    def solve(state, a):
        return np.linalg.solve(E, [a, r_dot, -model.w @ dynamics.bias(state)])

    for state in states[::10]:
        nu_dot_0, nu_dot_1, uv_dd_0, uv_dd_1 = model.accelerations(state, forward, jerk)
        nu_dot = solve(state, forward)
        np.testing.assert_allclose(nu_dot_0 + nu_dot_1 * r_dot, nu_dot, rtol=1e-12, atol=1e-12)
        ahead, behind = state.copy(), state.copy()
        ahead[3:] += h * nu_dot
        behind[3:] -= h * nu_dot
        rate = (solve(ahead, forward + h * jerk) - solve(behind, forward - h * jerk)) / (2 * h)
        np.testing.assert_allclose(uv_dd_0 + uv_dd_1 * r_dot, rate[:2], rtol=1e-6, atol=1e-7)


def test_lateral_row_is_the_closed_form_and_follows_a_new_actuation():
    """Vectoring's ``lateral`` row is ``(w^T M, -w.n) / |w^T M|``, and only while some working
    thruster pushes across the axis (recomputed when A changes, not kept from the last A)."""
    vehicle = vectored_rov()
    follower = PathFollower(Circle((0.0, 0.0), 10.0), vehicle.dynamics, unified=False)
    state = np.array([0.5, -10.5, 0.3, 0.4, 0.1, 0.05])
    follower.reset(state)
    weak = vehicle.geometry * np.array([1.0, 0.01, 0.0, 1.0])
    stack = follower._step_tasks(0.0, state, state.tolist(), weak, vehicle.lower, vehicle.upper)
    assert stack.law == "vectoring" and stack.names[0] == "lateral"
    law = follower._vectoring
    lateral = law.w @ np.asarray(vehicle.dynamics.M)
    size = np.linalg.norm(lateral)
    np.testing.assert_allclose(stack["lateral"].S[0], lateral / size, rtol=1e-14)
    assert stack["lateral"].target[0] == pytest.approx(
        -law.w @ vehicle.dynamics.bias(state) / size, rel=1e-13)
    pair = vehicle.geometry * np.array([1.0, 0.0, 0.0, 1.0])  # a new object, new entries
    assert follower._step_tasks(0.0, state, state.tolist(), pair, vehicle.lower,
                                vehicle.upper).names == ("thrust", "heading")


def test_a_new_actuation_object_is_decided_again_and_a_mutated_public_one_too():
    vehicle = crab3()
    follower = PathFollower(Circle((0.0, 0.0), 10.0), vehicle.dynamics,
                            orientation=FixedHeading(0.0))
    state = np.array([10.5, 0.3, 1.0, 0.8, 0.1, 0.05])
    follower.reset(state)
    A = vehicle.geometry.copy()
    follower._step_tasks(0.0, state, state.tolist(), A, vehicle.lower, vehicle.upper)
    assert follower.mode == "C+orientation"
    lost = vehicle.geometry * np.array([0.0, 1.0, 1.0])
    follower._step_tasks(0.01, state, state.tolist(), lost, vehicle.lower, vehicle.upper)
    assert follower.mode != "C+orientation"
    follower._step_tasks(0.02, state, state.tolist(), A, vehicle.lower, vehicle.upper)
    assert follower.mode == "C+orientation"
    A[:, 0] = 0.0  # the public path compares entries: an in-place change is seen
    follower.tasks(0.03, state, A, vehicle.lower, vehicle.upper)
    assert follower.mode != "C+orientation"


class _WithTwin(type(twin_propeller().dynamics)):
    """The twin propeller's model with a float twin ``bias_terms`` of its bias (written out)."""

    def bias(self, state):
        return super().bias(state)

    def bias_terms(self, u, v, r):
        """Damping plus the Coriolis-centripetal vector ``(-r p_y, r p_x, u p_y - v p_x)``
        of the momentum ``p = M[:2] nu`` (M symmetric)."""
        nu = np.array([u, v, r])
        p_x, p_y = np.asarray(self.M)[:2] @ nu
        coriolis = np.array([-r * p_y, r * p_x, u * p_y - v * p_x])
        return tuple(float(value) for value in self.linear_damping @ nu
                     + self.quadratic_damping @ (np.abs(nu) * nu) + coriolis)


class _WithoutTwin(type(twin_propeller().dynamics)):
    """The same model through ``bias`` only (a subclass overriding ``bias`` alone)."""

    def bias(self, state):
        return super().bias(state)


def test_a_float_twin_of_the_bias_gives_the_same_c_prime_and_vectoring_tasks():
    model = twin_propeller().dynamics
    assert np.allclose(model.M, np.asarray(model.M).T)
    twin = _WithTwin.__new__(_WithTwin)
    twin.__dict__.update(model.__dict__)
    plain = _WithoutTwin.__new__(_WithoutTwin)
    plain.__dict__.update(model.__dict__)
    _, _, _, states, arcs, _ = _closed_loop(TWIN, steps=100)
    vehicle = twin_propeller()
    A = vehicle.geometry * np.array([1.0, 1.0])
    for law in ("C'", "vectoring"):
        with_twin = PathFollower(Circle((0.0, 0.0), 30.0), twin, law=law)
        without = PathFollower(Circle((0.0, 0.0), 30.0), plain, law=law)
        inner = with_twin._law_c_prime(0.0) if law == "C'" else with_twin._law_vectoring(0.0)
        assert inner._bias_terms and not (
            without._law_c_prime(0.0) if law == "C'" else without._law_vectoring(0.0)
        )._bias_terms
        for state, s in zip(states, arcs, strict=True):
            with_twin.s = without.s = s
            got = with_twin.tasks(0.0, state, A)
            expected = without.tasks(0.0, state, A)
            assert got.names == expected.names
            for task, other in zip(got, expected, strict=True):
                np.testing.assert_allclose(task.target, other.target, rtol=1e-12, atol=1e-12)


def _halved(stack):
    """``stack`` with every task target halved (what the subclasses below return)."""
    return type(stack)(tuple(type(task)(task.name, task.S, 0.5 * task.target, task.priority,
                                        task.weight) for task in stack),
                       stack.law, stack.errors, stack.finished, stack.info)


def test_a_law_subclass_overriding_tasks_is_used_by_the_controller_step():
    from varact.guidance import LawC, VirtualTarget

    class Slower(LawC):
        def tasks(self, t, state, s, orientation=True):
            return _halved(super().tasks(t, state, s, orientation))

    vehicle = crab3()
    target = VirtualTarget(Circle((0.0, 0.0), 10.0))
    plain = Controller(vehicle, LawC(target, orientation=FixedHeading(0.0)), "qp", records=True)
    slower = Controller(vehicle, Slower(target, orientation=FixedHeading(0.0)), "qp",
                        records=True)
    state = np.array([-4.0, -12.0, 0.3, 0.5, 0.2, 0.1])
    for controller in (plain, slower):
        controller.reset(state)
    a = plain.step(0.0, state).stack
    b = slower.step(0.0, state).stack
    for task, other in zip(a, b, strict=True):
        assert np.array_equal(other.target, 0.5 * task.target)


@pytest.mark.parametrize("law_name", ["LawCPrime", "LawVectoring"])
def test_a_c_prime_or_vectoring_subclass_overriding_tasks_is_on_the_per_step_path(law_name):
    """The per-step ``_tasks`` of a subclass that overrides ``tasks`` alone is that ``tasks``."""
    import varact.guidance as guidance
    from varact.guidance import VirtualTarget

    base = getattr(guidance, law_name)

    class Halved(base):
        def tasks(self, t, state, s, A=None):
            return _halved(super().tasks(t, state, s, A))

    vehicle = twin_propeller() if law_name == "LawCPrime" else vectored_rov()
    A = vehicle.geometry * (np.ones(2) if law_name == "LawCPrime"
                            else np.array([1.0, 0.0, 0.0, 1.0]))
    target = VirtualTarget(Circle((0.0, 0.0), 20.0))
    state = np.array([1.0, -19.0, 0.2, 1.0, 0.1, 0.05])
    plain = base(target, vehicle.dynamics)._tasks(0.0, state.tolist(), 0.5, A)
    halved = Halved(target, vehicle.dynamics)._tasks(0.0, state.tolist(), 0.5, A)
    assert len(plain) == len(halved) > 0
    for task, other in zip(plain, halved, strict=True):
        assert np.array_equal(other.target, 0.5 * task.target)
