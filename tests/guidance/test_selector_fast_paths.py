"""The selector's per-step path (a new A every step) against the general computation, bit for bit.

The follower calls :meth:`LawSelector._select_checked` (no input checks), the reasons are built
when first read, and the measures are computed with fewer NumPy calls: each must give the same
decisions, the same measures to the last bit and the same reason text as the general path.
"""

import copy
import dataclasses
import math
import pickle

import numpy as np
import pytest

from varact._validation import as_finite_array
from varact.errors import ValidationError
from varact.guidance import Circle, FixedHeading, LawSelector, PathFollower
from varact.guidance.selector import LawDecision, forward_axis
from varact.plant import crab3, seed_auv, twin_propeller, vectored_rov


def bits(value):
    """A value with its floats as hex strings (bit-for-bit comparison, signed zeros included)."""
    if isinstance(value, float):
        return value.hex()
    if isinstance(value, dict):
        return {key: bits(item) for key, item in value.items()}
    if isinstance(value, (list, tuple)):
        return [bits(item) for item in value]
    return value


def reference_measures(A, scale, lower=None, upper=None, demand=None):
    """The measures written with numpy.linalg and ndarray methods, as the module docstring says."""
    A = np.array(A, dtype=float)
    scaled = A.copy()
    scaled[2] /= scale
    forces = A[:2]
    if forces.shape[1] > 1:
        left, values, _ = np.linalg.svd(forces, full_matrices=False)
        force_spread = 0.0 if values[0] <= 0.0 else float(values[1] / values[0])
    else:
        left, force_spread = None, 0.0

    def spread(rows, index):
        if rows.shape[1] <= index:
            return 0.0
        values = np.linalg.svd(rows, compute_uv=False)
        return 0.0 if values[0] <= 0.0 else float(values[index] / values[0])

    rank3 = spread(scaled, 2)
    if np.abs(forces).max() > 0.0:
        if left is None:
            left = np.linalg.svd(forces, full_matrices=False)[0]
        e = left[:, 0]
        push = e @ forces
        preference, total = float(push.sum()), float(np.abs(push).sum())
        if abs(preference) <= 1e-9 * max(total, 1e-300):
            preference = e[0] if abs(e[0]) > 1e-12 else e[1]
        if preference < 0:
            e = -e
        alpha = math.atan2(e[1], e[0])
        alpha = math.pi - (math.pi - alpha) % (2.0 * math.pi)
        along = math.cos(alpha) * A[0] + math.sin(alpha) * A[1]
        turn = spread(np.vstack([along, scaled[2]]), 1)
    else:
        turn = 0.0
    measures = {"force_spread": force_spread, "rank3_spread": rank3, "turn_spread": turn}
    if lower is not None and demand is not None:
        unit = np.stack([np.cos(np.linspace(0.0, 2.0 * math.pi, 72, endpoint=False)),
                         np.sin(np.linspace(0.0, 2.0 * math.pi, 72, endpoint=False))])
        along = unit.T @ A[:2]
        capability = float(np.maximum(along * upper, along * lower).sum(axis=1).min())
        measures["lateral_capability"] = capability
        measures["lateral_ratio"] = math.inf if demand == 0.0 and capability > 0.0 else (
            capability / demand if demand > 0.0 else 0.0)
        measures["demand"] = demand
    return measures


def ramps():
    """(name, matrices, lower, upper, demand): one thruster (then a second) fading to zero."""
    cases = []
    for make in (crab3, twin_propeller, seed_auv, vectored_rov):
        vehicle = make()
        n = vehicle.n_thrusters
        for first in range(n):
            matrices = []
            for value in np.linspace(1.0, 0.0, 60):
                d = np.ones(n)
                d[first] = value
                d[(first + 1) % n] = min(1.0, 2.0 * value)
                matrices.append(vehicle.geometry * d)
            cases.append((f"{make.__name__}-T{first + 1}", matrices, vehicle.lower,
                          vehicle.upper, 2.0))
    return cases


def random_cases(count=60, seed=3):
    rng = np.random.default_rng(seed)
    cases = []
    for index in range(count):
        n = int(rng.integers(1, 6))
        base = rng.normal(size=(3, n)) * rng.choice([1e-3, 1.0, 1e3])
        if index % 4 == 0:
            base[:, rng.integers(0, n)] = 0.0
        if index % 5 == 0 and n > 1:
            base[:2, 1] = -0.5 * base[:2, 0]  # antiparallel pair: rank-deficient forces
        matrices = [base * rng.uniform(0.0, 1.0, n) for _ in range(4)]
        lower, upper = -rng.uniform(0.0, 3.0, n), rng.uniform(0.1, 3.0, n)
        cases.append((f"random-{index}", matrices, lower, upper,
                       float(rng.uniform(0.0, 5.0)) if index % 3 else None))
    return cases


CASES = ramps() + random_cases()


@pytest.mark.parametrize("name, matrices, lower, upper, demand", CASES,
                         ids=[case[0] for case in CASES])
def test_measures_are_the_general_computation_bit_for_bit(name, matrices, lower, upper,
                                                          demand):
    selector = LawSelector()
    bounded = demand is not None
    low, high = (lower, upper) if bounded else (None, None)
    previous = None
    for A in matrices:
        decision = selector.select(0.0, A, low, high, demand)
        want = reference_measures(A, selector.length_scale, low, high, demand)
        assert bits(decision.measures) == bits(want)
        if decision.law == "C'":  # the axis from its own SVD, as the public function finds it
            assert bits(decision.forward_axis) == bits(forward_axis(A, low, high, previous))
        previous = decision.forward_axis


@pytest.mark.parametrize("name, matrices, lower, upper, demand", CASES,
                         ids=[case[0] for case in CASES])
def test_checked_entry_and_late_reasons_equal_select_with_reasons_read_at_once(
        name, matrices, lower, upper, demand):
    names = [f"N{i}" for i in range(matrices[0].shape[1])]
    eager, checked = LawSelector(), LawSelector(thruster_names=list(names))
    decisions, reasons = [], []
    for k, A in enumerate(matrices):
        t = 0.25 * k
        bounded = demand is not None
        low, high = (lower, upper) if bounded else (None, None)
        want = eager.select(t, A, low, high, demand, names)
        reasons.append(want.reason)  # built right away
        own = A.copy()
        got = checked._select_checked(t, own, low, high, demand, None, own.copy())
        own[:] = np.nan  # the caller's array changes afterwards: the reason does not
        decisions.append((want, got))
    checked.thruster_names[:] = ["changed"] * len(names)  # nor with the names
    for (want, got), reason in zip(decisions, reasons, strict=True):
        assert (got.law, got.orientation, got.mode) == (want.law, want.orientation, want.mode)
        assert bits(got.forward_axis) == bits(want.forward_axis)
        assert bits(got.measures) == bits(want.measures)
        assert got.reason == reason == want.reason  # read late, after the changes
    assert [(e.time, e.previous, e.new, e.reason) for e in checked.events] == \
        [(e.time, e.previous, e.new, e.reason) for e in eager.events]


def late_decision():
    vehicle = crab3()
    selector = LawSelector()
    selector.select(0.0, vehicle.geometry * np.array([0.06, 1.0, 1.0]), vehicle.lower,
                    vehicle.upper, 2.0)  # the first decision: an event, so a reason at once
    A = vehicle.geometry * np.array([0.05, 1.0, 1.0])  # T1 weak: the status names it
    return selector.select(0.1, A, vehicle.lower, vehicle.upper, 2.0), A


def test_a_late_reason_behaves_as_a_field():
    decision, A = late_decision()
    assert object.__getattribute__(decision, "_explain") is not None  # not built yet
    twin = LawDecision(decision.law, decision.orientation, decision.forward_axis,
                       dict(decision.measures), late_decision()[0].reason)
    assert decision == twin and repr(decision) == repr(twin)
    assert "T1 at 5 % of the strongest" in decision.reason
    assert object.__getattribute__(decision, "_explain") is None  # built once, then kept
    for other in (late_decision()[0], ):
        assert pickle.loads(pickle.dumps(other)).reason == twin.reason
        assert copy.copy(other).reason == twin.reason
        assert dataclasses.replace(other, law="C").reason == twin.reason
        assert dataclasses.asdict(other)["reason"] == twin.reason
    with pytest.raises(AttributeError):
        decision.missing  # noqa: B018 - other names still raise
    with pytest.raises(dataclasses.FrozenInstanceError):
        decision.reason = "x"
    assert LawDecision("C", True, None).reason == ""  # the public constructor is unchanged


def test_public_select_keeps_its_checks():
    vehicle = crab3()
    selector = LawSelector()
    with pytest.raises(ValidationError, match="A"):
        selector.select(0.0, vehicle.geometry * np.array([np.nan, 1.0, 1.0]))
    with pytest.raises(ValidationError, match="lower"):
        selector.select(0.0, vehicle.geometry, vehicle.lower[:2], vehicle.upper, 1.0)
    with pytest.raises(ValidationError, match="demand"):
        selector.select(0.0, vehicle.geometry, vehicle.lower, vehicle.upper, -1.0)
    assert selector.current is None and selector.events == []  # a refused call changes nothing


def weakening_follower(**options):
    vehicle = crab3()
    follower = PathFollower(Circle((0.0, 0.0), 10.0), vehicle.dynamics,
                            orientation=FixedHeading(math.pi / 4), **options)
    return vehicle, follower


@pytest.mark.parametrize("unified", [True, False])
def test_follower_per_step_path_equals_its_public_tasks_over_a_weakening_ramp(unified):
    vehicle, fast = weakening_follower(unified=unified)
    _, general = weakening_follower(unified=unified)
    state = np.array([-4.0, -12.0, 0.0, 0.5, 0.0, 0.0])
    fast.reset(state)
    general.reset(state)
    rng = np.random.default_rng(11)
    for k, value in enumerate(np.linspace(1.0, 0.0, 150)):
        t = 0.01 * k
        A = vehicle.geometry * np.array([value, 1.0, 0.5 + 0.5 * value])
        A.setflags(write=False)
        values = state.tolist()
        got = fast._step_tasks(t, state, values, A, vehicle.lower, vehicle.upper)
        want = general.tasks(t, state, A, vehicle.lower, vehicle.upper)
        assert got.law == want.law and fast.mode == general.mode
        assert [(task.name, task.S.tobytes(), task.target.tobytes(), task.priority,
                 bits(task.weight)) for task in got.tasks] == \
            [(task.name, task.S.tobytes(), task.target.tobytes(), task.priority,
              bits(task.weight)) for task in want.tasks]
        assert bits(fast.decision.measures) == bits(general.decision.measures)
        assert fast.last_reason == general.last_reason
        assert fast.decision.reason == general.decision.reason
        state = state + rng.normal(scale=0.01, size=6)
    assert [(e.time, e.previous, e.new, e.reason) for e in fast.events] == \
        [(e.time, e.previous, e.new, e.reason) for e in general.events]


def test_follower_reuses_its_decision_for_equal_entries_only():
    vehicle, follower = weakening_follower()
    state = np.array([-4.0, -12.0, 0.0, 0.5, 0.0, 0.0])
    follower.reset(state)
    A = vehicle.geometry * np.array([0.5, 1.0, 0.0])
    first = follower._decide(0.0, A, vehicle.lower, vehicle.upper, True)
    same = follower._decide(0.01, A.copy(), vehicle.lower, vehicle.upper, True)
    signed = np.where(A == 0.0, -A, A)  # the same values, zeros with their sign flipped
    assert np.signbit(signed).tolist() != np.signbit(A).tolist()
    assert same is first and follower._decide(0.02, signed, vehicle.lower, vehicle.upper,
                                              True) is first
    changed = A.copy()
    changed[0, 0] = np.nextafter(changed[0, 0], 1.0)  # one ulp
    assert follower._decide(0.03, changed, vehicle.lower, vehicle.upper, True) is not first
    follower.reset(state)  # a reset forgets the matrix
    assert follower._decide(0.0, A, vehicle.lower, vehicle.upper, True) is not first


def test_follower_calls_an_overridden_select_and_checks_a_bad_demand():
    calls = []

    class Counting(LawSelector):
        def select(self, *args, **kwargs):
            calls.append(args[0])
            return super().select(*args, **kwargs)

    vehicle = crab3()
    follower = PathFollower(Circle((0.0, 0.0), 10.0), vehicle.dynamics, selector=Counting())
    state = np.array([-4.0, -12.0, 0.0, 0.5, 0.0, 0.0])
    follower.reset(state)
    follower._step_tasks(0.0, state, state.tolist(), vehicle.geometry, vehicle.lower,
                         vehicle.upper)
    assert calls == [0.0]

    class NanDrag:
        M = vehicle.dynamics.M

        def bias(self, state):
            return np.array([np.nan, 0.0, 0.0])

    broken = PathFollower(Circle((0.0, 0.0), 10.0), NanDrag())
    broken.reset(state)
    with pytest.raises(ValidationError, match="demand"):
        broken._step_tasks(0.0, state, state.tolist(), vehicle.geometry, vehicle.lower,
                           vehicle.upper)


def test_circle_curvature_is_the_evaluated_one():
    class Wavy(Circle):
        def _local(self, s):
            x, y, heading, kappa, rate = super()._local(s)
            return x, y, heading, 2.0 * kappa, rate

    for path in (Circle((1.0, 2.0), 7.0), Circle((0.0, 0.0), 3.0, clockwise=True),
                 Wavy((0.0, 0.0), 4.0)):
        for s in (0.0, 0.3, -12.0, path.length, 3.5 * path.length, 1e12):
            assert bits(path.curvature(s)) == bits(path.evaluate(s).curvature)
        for bad in (math.nan, math.inf):
            with pytest.raises((ValueError, OverflowError)):
                path.curvature(bad)


def test_as_finite_array_fast_path_accepts_and_refuses_as_the_full_check():
    good = np.arange(6.0).reshape(3, 2)
    assert as_finite_array("A", good, (3, None)) is good
    assert as_finite_array("A", good, (None, 2)) is good
    for shape in ((3,), (2, None), (3, 3), (3, 2, 1)):
        with pytest.raises(ValidationError, match="shape"):
            as_finite_array("A", good, shape)
    for bad in (np.nan, np.inf, -np.inf):
        with_bad = good.copy()
        with_bad[1, 1] = bad
        with pytest.raises(ValidationError):
            as_finite_array("A", with_bad, (3, 2))
    bounds = np.array([1.0, np.inf, 2.0])
    assert as_finite_array("upper", bounds, (3,), allow_inf=True) is bounds
    with pytest.raises(ValidationError, match="NaN"):
        as_finite_array("upper", np.array([1.0, np.nan, 0.0]), (3,), allow_inf=True)
    big = np.full(3, 1e308)  # a sum that overflows: the full check, which accepts it
    with np.errstate(over="ignore"):
        assert np.array_equal(as_finite_array("x", big, (3,)), big)
