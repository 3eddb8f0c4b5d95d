"""The per-step guidance's written-out arithmetic and plans against the general path, bit for bit.

The laws' per-step path writes out, for the default objects, what the general path calls:
``ApproachAngle.rates``, a constant ``SpeedReference``, the frenet functions
(``target_acceleration``, ``error_accelerations``), ``Path._closed_values`` with
``Arc._local`` (a circle), and the float twin ``bias_jacobian_rows`` of ``bias_jacobian``. Each
is compared here with the general path (a subclass or a model that takes it) on recorded and
random states: the same operations in the same order must give the same bits. The follower's
plan (law C alone while its decision holds) is compared with the full evaluation and
checked to be dropped when what it rests on changes.
"""

import math

import numpy as np
import pytest

from varact.guidance import (
    ApproachAngle,
    Arc,
    Circle,
    FixedHeading,
    Line,
    PathFollower,
    SpeedReference,
    VirtualTarget,
)
from varact.guidance.frenet import error_accelerations, target_acceleration
from varact.guidance.law_c_prime import LawCPrime
from varact.guidance.law_vectoring import LawVectoring
from varact.guidance.paths.base import Path
from varact.plant import crab3, twin_propeller, vectored_rov

from .test_step_path import ROV, TWIN, _closed_loop


class _GeneralApproach(ApproachAngle):
    """The same approach angle through ``rates`` (not the default class: not written out)."""


def _general_speed(value):
    return SpeedReference(function=lambda t: (value, 0.0, 0.0))


def _with_array_jacobian(dynamics):
    """The model with its bias twin, its Jacobian through ``bias_jacobian`` (array path)."""

    class ArrayJacobian(type(dynamics)):
        def bias_jacobian(self, state):
            return super().bias_jacobian(state)

    model = ArrayJacobian.__new__(ArrayJacobian)
    model.__dict__.update(dynamics.__dict__)
    return model


def _same(stack, other):
    assert stack.names == other.names and stack.law == other.law
    for task, twin in zip(stack, other, strict=True):
        assert task.S.tobytes() == twin.S.tobytes()
        assert task.target.tobytes() == twin.target.tobytes()
        assert task.priority == twin.priority and task.weight == twin.weight
    assert stack.errors == other.errors and stack.finished == other.finished
    assert stack.info == other.info


def _states(case, steps=200):
    """Recorded closed-loop states and arc lengths, then perturbed copies (low speed too)."""
    vehicle, _, times, states, arcs, _ = _closed_loop(case, steps=steps)
    rng = np.random.default_rng(11)
    extra = []
    for state, s in zip(states[::20], arcs[::20], strict=True):
        moved = state + rng.normal(0.0, [0.5, 0.5, 0.3, 0.2, 0.2, 0.1])
        extra.append((moved, s + rng.normal(0.0, 0.3)))
        slow = moved.copy()
        slow[3:5] *= 0.01  # below the laws' min_speed
        extra.append((slow, s))
    return vehicle, list(zip(states, arcs, strict=True)) + extra


@pytest.mark.parametrize("law_class,case", [(LawCPrime, TWIN), (LawVectoring, ROV)],
                         ids=["C'", "vectoring"])
def test_written_out_rates_speed_and_jacobian_are_the_general_path(law_class, case):
    vehicle, states = _states(case)
    make, path, _, d, _ = case
    A = vehicle.geometry * d
    target = VirtualTarget(path)
    fast = law_class(target, vehicle.dynamics, 0.0, speed=1.0)
    # the general rates and speed, and the Jacobian through bias_jacobian (the array path);
    # the bias twin kept on both sides (its own equality is the plant's test)
    general = law_class(target, _with_array_jacobian(vehicle.dynamics), 0.0,
                        speed=_general_speed(1.0), approach=_GeneralApproach())
    if law_class is LawCPrime:
        assert fast.model._jacobian_rows and not general.model._jacobian_rows
    else:
        assert fast._jacobian_rows and not general._jacobian_rows
    assert fast._bias_terms and general._bias_terms
    kinds = set()
    for state, s in states:
        values = state.tolist()
        stack = fast._tasks(0.3, values, s, A)
        kinds.add((stack.info.get("low_speed"), stack.info.get("aligned")))
        _same(stack, general._tasks(0.3, values, s, A))
    if law_class is LawCPrime:
        assert {kind[0] for kind in kinds} == {True, False}  # both branches of C' compared


def test_c_prime_delta_ddot_is_the_frenet_functions_and_the_approach_rates():
    """``delta_ddot`` of C' from ``target_acceleration``, ``error_accelerations`` and
    ``ApproachAngle.rates`` on the law's own ``nu_dot`` and ``psi_dot``: the same bits."""
    vehicle, states = _states(TWIN)
    target = VirtualTarget(TWIN[1])
    law = LawCPrime(target, vehicle.dynamics, 0.0)
    A = vehicle.geometry
    checked = 0
    for state, s in states:
        stack = law._tasks(0.0, state.tolist(), s, A)
        if stack.info["low_speed"]:
            continue
        e = stack.errors
        nu_dot, psi_dot = stack.info["nu_dot"], stack.info["psi_dot"]
        s_ddot = 0.0 if e.at_end else target_acceleration(e.nu, nu_dot, e.psi, psi_dot,
                                                          e.s1_dot, target.k_s)
        _, y1_ddot = error_accelerations(e.nu, nu_dot, e.psi, psi_dot, e.s1, e.y1, e.s1_dot,
                                         e.y1_dot, e.kappa, e.dkappa, e.s_dot, s_ddot)
        delta, delta_dot, delta_ddot = law.approach.rates(e.y1, e.y1_dot, y1_ddot)
        assert (stack.info["delta"], stack.info["delta_dot"], stack.info["delta_ddot"]) == \
            (delta, delta_dot, delta_ddot)
        checked += 1
    assert checked > 100


def test_vectoring_chi_ddot_is_the_frenet_functions_and_the_approach_rates():
    """``chi_d_ddot`` of the vectoring law from the predicted acceleration through
    ``target_acceleration``, ``error_accelerations`` and ``ApproachAngle.rates``."""
    vehicle, states = _states(ROV)
    target = VirtualTarget(ROV[1])
    law = LawVectoring(target, vehicle.dynamics, 0.0)
    M = np.asarray(vehicle.dynamics.M)
    mass = 0.5 * (float(M[0, 0]) + float(M[1, 1]))
    for state, s in states:
        wanted = law.wanted_force(0.0, state, s)
        e = target.errors(state, s)
        x, y, theta, u, v, r = state.tolist()
        ct, st = math.cos(theta), math.sin(theta)
        px_dot, py_dot = ct * u - st * v, st * u + ct * v
        Fx, Fy = wanted["F_x"], wanted["F_y"]
        ex, ey = math.cos(theta + law.alpha), math.sin(theta + law.alpha)
        along = ex * Fx + ey * Fy
        px_ddot = wanted["a_x"] + (along * ex - Fx) / mass
        py_ddot = wanted["a_y"] + (along * ey - Fy) / mass
        if e.nu > 1e-9 and not e.at_end:
            nu_dot = (px_dot * px_ddot + py_dot * py_ddot) / e.nu
            psi_dot = (px_dot * py_ddot - py_dot * px_ddot) / (e.nu * e.nu) - e.kappa * e.s_dot
            s_ddot = target_acceleration(e.nu, nu_dot, e.psi, psi_dot, e.s1_dot, target.k_s)
            _, y1_ddot = error_accelerations(e.nu, nu_dot, e.psi, psi_dot, e.s1, e.y1,
                                             e.s1_dot, e.y1_dot, e.kappa, e.dkappa, e.s_dot,
                                             s_ddot)
        else:
            s_ddot, y1_ddot = 0.0, 0.0
        _, _, delta_ddot = law.approach.rates(e.y1, e.y1_dot, y1_ddot)
        assert wanted["chi_d_ddot"] == e.dkappa * e.s_dot ** 2 + e.kappa * s_ddot + delta_ddot
        assert list(wanted) == ["chi_d", "chi_d_dot", "chi_d_ddot", "a_x", "a_y", "F_x", "F_y",
                                "F_dot_x", "F_dot_y", "F_ddot_x", "F_ddot_y", "nu_dot_u",
                                "nu_dot_v", "delta", "delta_dot", "e_v"]


@pytest.mark.parametrize("path", [Circle((1.0, -2.0), 7.0), Circle((0.0, 0.0), 3.0, 0.4, True),
                                  Circle((5.0, 5.0), 0.1)], ids=["ccw", "cw", "small"])
def test_a_circle_evaluates_as_the_general_lap_counting(path):
    rng = np.random.default_rng(4)
    length = path.length
    values = list(rng.uniform(-5.0 * length, 5.0 * length, 2000))
    values += [0.0, -0.0, length, -length, 3.0 * length, np.nextafter(length, 0.0),
               np.nextafter(3 * length, 0.0), 1e-300, -1e-300, 1e6 * length]
    for s in values:
        assert path._closed_values(float(s)) == Path._closed_values(path, float(s))


def test_a_circle_subclass_with_its_own_local_gets_the_general_lap_counting():
    class Shifted(Circle):
        def _local(self, s):
            x, y, heading, kappa, dkappa = super()._local(s)
            return x + 1.0, y, heading, kappa, dkappa

    path = Shifted((0.0, 0.0), 2.0)
    assert type(path)._closed_values is Path._closed_values
    assert path.evaluate(0.5).x == Circle((0.0, 0.0), 2.0).evaluate(0.5).x + 1.0
    assert Arc((0.0, 0.0), 2.0, 0.0, 1.0).evaluate(1.0) == \
        Path.evaluate(Arc((0.0, 0.0), 2.0, 0.0, 1.0), 1.0)


def _crab(**options):
    vehicle = crab3()
    follower = PathFollower(Circle((0.0, 0.0), 10.0), vehicle.dynamics,
                            orientation=FixedHeading(0.3), **options)
    state = np.array([10.5, 0.3, 1.0, 0.8, 0.1, 0.05])
    follower.reset(state)
    return vehicle, follower, state


def test_the_law_c_plan_gives_the_full_evaluation_and_its_mode_and_events():
    vehicle, planned, state = _crab()
    _, full, _ = _crab()
    A = vehicle.geometry.copy()
    A.setflags(write=False)
    rng = np.random.default_rng(9)
    for k in range(50):
        moved = state + rng.normal(0.0, 0.2, 6)
        stack = planned._step_tasks(0.01 * k, moved, moved.tolist(), A, vehicle.lower,
                                    vehicle.upper, True)
        expected = full._evaluate(0.01 * k, moved, moved.tolist(), A, vehicle.lower,
                                  vehicle.upper, full._decide(0.0, A, vehicle.lower,
                                                              vehicle.upper))
        _same(stack, expected)
        assert planned.mode == full.mode == "C+orientation"
        planned.s = full.s = planned.s + 0.01
    assert planned._plan is planned.decision  # the plan ran
    assert [event.new for event in planned.events] == [event.new for event in full.events]


def test_the_law_c_plan_is_dropped_when_what_it_rests_on_changes():
    vehicle, follower, state = _crab()
    A = vehicle.geometry.copy()
    values = state.tolist()

    def step(t, matrix=A):
        return follower._step_tasks(t, state, values, matrix, vehicle.lower, vehicle.upper)

    step(0.0)
    step(0.01)
    assert follower._plan is follower.decision and follower.mode == "C+orientation"
    follower.law_c.orientation = None  # the mode follows the law's orientation target
    assert step(0.02).names == ("speed", "course") and follower.mode == "C"
    follower.law_c.orientation = FixedHeading(0.1)
    step(0.03)
    assert follower.mode == "C+orientation"
    follower.safe_stop(0.04, state, A, "a test")  # the held heading is set, the plan dropped
    assert follower._plan is None
    step(0.05)
    assert follower._hold_heading is None
    lost = vehicle.geometry * np.array([1.0, 0.0, 1.0])  # a new decision
    step(0.06, lost)
    assert follower._plan is not None and follower._plan is follower.decision
    other = follower.law_c.__class__(follower.target, orientation=FixedHeading(-0.2))
    follower.law_c = other  # another law-C object: evaluated, not the old plan
    stack = step(0.07)
    assert stack.info["theta_d"] == -0.2
    follower.reset(state)
    assert follower._plan is None


def test_a_blended_decision_gets_no_law_c_plan():
    from .ramp_study import twin_with_bow

    vehicle = twin_with_bow()
    follower = PathFollower(Circle((0.0, 0.0), 30.0), vehicle.dynamics, speed=1.5,
                            unified=False)
    state = np.array([30.0, 0.0, math.pi / 2, 1.5, 0.0, 0.0])
    follower.reset(state)
    A = vehicle.geometry * np.array([1.0, 1.0, 0.2])
    follower._step_tasks(0.0, state, state.tolist(), A, vehicle.lower, vehicle.upper)
    if follower.decision.law == "C":
        lam = follower.authority(follower.decision.measures)
        if 1e-3 < lam < 0.999:
            assert follower._plan is None  # unified could be switched on: no plan
            follower.unified = True
            stack = follower._step_tasks(0.01, state, state.tolist(), A, vehicle.lower,
                                         vehicle.upper)
            assert stack.law == "unified"


def test_open_paths_are_not_affected():
    target = VirtualTarget(Line((0.0, 0.0), (10.0, 0.0)))
    law = LawCPrime(target, twin_propeller().dynamics)
    state = [10.5, 0.2, 0.0, 1.0, 0.0, 0.0]
    stack = law._tasks(0.0, state, 10.0, None)
    assert stack.errors.at_end and stack.finished
    rov = LawVectoring(target, vectored_rov().dynamics)
    assert rov._tasks(0.0, state, 10.0, None).finished


@pytest.mark.parametrize("case,mode", [(TWIN, "C'"), (ROV, "vectoring")], ids=["C'", "vectoring"])
def test_the_turning_plans_give_the_full_evaluation(case, mode):
    vehicle, states = _states(case, steps=120)
    make, path, options, d, _ = case
    A = vehicle.geometry * d
    A.setflags(write=False)
    planned = PathFollower(path, vehicle.dynamics, **options)
    full = PathFollower(path, vehicle.dynamics, **options)
    planned.reset(states[0][0])
    full.reset(states[0][0])
    for k, (state, s) in enumerate(states):
        planned.s = full.s = s
        stack = planned._step_tasks(0.01 * k, state, state.tolist(), A, vehicle.lower,
                                    vehicle.upper, True)
        decision = full._decide(0.0, A, vehicle.lower, vehicle.upper)
        _same(stack, full._evaluate(0.01 * k, state, state.tolist(), A, vehicle.lower,
                                    vehicle.upper, decision))
        assert planned.mode == full.mode == mode
    assert planned._plan is planned.decision and planned._plan_mode == mode


def test_a_c_prime_plan_falls_back_to_vectoring_at_a_state_and_comes_back():
    vehicle, states = _states(TWIN, steps=60)
    A = vehicle.geometry.copy()
    follower = PathFollower(TWIN[1], vehicle.dynamics)
    follower.reset(states[0][0])

    def step(k):
        state, s = states[k]
        follower.s = s
        return follower._step_tasks(0.01 * k, state, state.tolist(), A, vehicle.lower,
                                    vehicle.upper)

    assert step(0).law == "C'" and step(1).law == "C'" and follower._plan_mode == "C'"
    prime = follower._prime
    tolerance = prime.factor_tolerance
    prime.factor_tolerance = 1e9  # C' fails at every state: vectoring, step by step
    assert step(2).law == "vectoring" and follower.mode == "vectoring"
    assert step(3).law == "vectoring"
    prime.factor_tolerance = tolerance
    assert step(4).law == "C'" and follower.mode == "C'"
    assert [event.new for event in follower.events] == ["C'", "vectoring", "C'"]
    follower.law = "vectoring"  # the law setting is part of the plan
    stack = step(5)
    assert stack.law == "vectoring" and follower.mode == "vectoring"
