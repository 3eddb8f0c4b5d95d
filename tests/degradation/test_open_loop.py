"""Degradation suite, open loop: d ramps (uniform, per thruster, 1 -> 0) and steps, every step
checked: the path task is delivered whenever an independent LP/MILP over the bounds says it is
attainable, forces within bounds and rate limits, no thrust lost at dead-zone edges, the
orientation task gives way before the path task, and the selector keeps law C while rank-3
actuation can deliver."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from varact.guidance import LawSelector

from .attainability import HQP_REL, REL, attainable, delivered
from .cases import LIMITED, OPTIMAL, VEHICLES, run_sequence, sequences


def selector_is_scale_free() -> bool:
    """Whether the law selector keeps law C+orientation for crab3 at uniform d = 0.3.

    (Each thruster still gives 0.6 N there; the guidance engineer's issue 10 item 1.)
    """
    vehicle = VEHICLES["crab3"].vehicle
    decision = LawSelector().select(0.0, vehicle.geometry * 0.3, vehicle.lower, vehicle.upper)
    return decision.mode == "C+orientation"


SCALE_FREE = selector_is_scale_free()


def _cases():
    for name, case in VEHICLES.items():
        for label in sequences(case.vehicle.n_thrusters):
            # the heavy ones: branch and bound on every step, six thrusters
            heavy = name == "crab3-dead-zone" or (name == "supply-vessel" and "T" in label)
            yield pytest.param(name, label, id=f"{name}-{label}".replace(" ", "_"),
                               marks=[pytest.mark.slow] if heavy else [])


def _check_limits_rates_dead_zones(steps):
    for step in steps:
        p, f = step.problem, step.forces
        slack = 1e-9 * np.maximum(np.abs(p.lo), np.abs(p.hi)) + 1e-12
        assert np.all(f >= p.lower - slack) and np.all(f <= p.upper + slack)
        if step.previous is not None:
            allowed = p.rate_limits * p.dt
            assert np.all(np.abs(f - step.previous) <= allowed * (1 + 1e-9) + 1e-12)
        # no thrust lost at a dead-zone edge: a non-zero command is outside the dead zone
        zones = p.dead_zones
        lost = (f != 0.0) & (np.abs(f) < zones)
        window_inside = (p.hi < zones) & (p.lo > -zones)  # the rate window excludes both edges
        assert not np.any(lost & ~window_inside), (f, zones)


@pytest.mark.parametrize("allocator", LIMITED)
@pytest.mark.parametrize(("name", "label"), list(_cases()))
def test_limits_rates_and_dead_zone_edges(name, label, allocator):
    case = VEHICLES[name]
    ds = sequences(case.vehicle.n_thrusters)[label]
    _check_limits_rates_dead_zones(run_sequence(case, allocator, ds))


def _path_missed_only_when_unattainable(steps, joint_only: bool, rel: float = REL):
    checked = missed = 0
    for step in steps:
        p = step.problem
        path = p.tasks[0]
        zones = p.dead_zones if p.has_dead_zones else None
        if delivered(step.path_residual, path.target, rel):
            checked += 1
            continue
        missed += 1
        if not attainable(path.G, path.target, p.lo, p.hi, zones):
            continue
        # attainable alone: only a weighted allocator may trade it, against an orientation
        # level it cannot meet at the same time (the orientation then gives way more)
        assert joint_only and len(p.tasks) > 1, (step.d, step.path_residual)
        assert not attainable(p.G, p.target, p.lo, p.hi, zones), step.d
        path_share = np.abs(step.path_residual).max() / np.abs(path.target).max()
        orientation = p.tasks[1]
        orientation_share = np.abs(step.orientation_residual).max() / max(
            np.abs(orientation.target).max(), 1e-12)
        assert path_share <= 1e-2 and path_share < orientation_share, (step.d, path_share)
    return checked, missed


@pytest.mark.parametrize("allocator", OPTIMAL)
@pytest.mark.parametrize(("name", "label"), list(_cases()))
def test_path_delivered_whenever_attainable(name, label, allocator):
    case = VEHICLES[name]
    ds = sequences(case.vehicle.n_thrusters)[label]
    weighted = allocator != "hqp"
    rel = REL if weighted else HQP_REL
    steps = run_sequence(case, allocator, ds)
    _path_missed_only_when_unattainable(steps, joint_only=weighted, rel=rel)
    # without the orientation level (law C after it is dropped) no trade is allowed at all
    _path_missed_only_when_unattainable(run_sequence(case, allocator, ds, orientation=False),
                                        joint_only=False, rel=rel)


@pytest.mark.parametrize("name", ["crab3", "seed-auv", "supply-vessel"])
def test_orientation_gives_way_before_the_path(name):
    # uniform ramp with strict priorities: the first step where a task is missed misses the
    # orientation task, and the path task is missed only at smaller d
    case = VEHICLES[name]
    steps = run_sequence(case, "hqp", sequences(case.vehicle.n_thrusters)["uniform ramp"])
    orientation_missed = [i for i, s in enumerate(steps) if not delivered(
        s.orientation_residual, s.problem.tasks[1].target, HQP_REL)]
    path_missed = [i for i, s in enumerate(steps)
                   if not delivered(s.path_residual, s.problem.tasks[0].target, HQP_REL)]
    assert path_missed, "the ramp reaches d = 0: the path is eventually missed"
    assert orientation_missed and orientation_missed[0] <= path_missed[0]
    # and once the path is missed, the orientation is too (it never takes the thrust first)
    assert set(path_missed) <= set(orientation_missed) | {len(steps) - 1}


@pytest.mark.xfail(not SCALE_FREE, strict=True,
                   reason="needs the scale-free law selector (guidance, issue 10 item 1)")
@pytest.mark.parametrize("name", ["crab3", "seed-auv", "supply-vessel"])
def test_law_c_kept_while_rank_three_actuation_can_deliver(name):
    # a light demand (a tenth of the suite's), attainable down to small d
    base = VEHICLES[name]
    case = replace(base, path_acceleration=tuple(0.1 * a for a in base.path_acceleration),
                   orientation_acceleration=tuple(0.1 * a for a in base.orientation_acceleration))
    vehicle = case.vehicle
    selector = LawSelector()
    checked = 0
    for d in sequences(vehicle.n_thrusters)["uniform ramp"]:
        A = vehicle.geometry * d
        decision = selector.select(0.0, A, vehicle.lower, vehicle.upper)
        problem = case.problem(d)
        if attainable(problem.G, problem.target, problem.lower, problem.upper):
            checked += 1
            assert decision.mode == "C+orientation", (d[0], decision.mode)
        path = problem.tasks[0]
        if attainable(path.G, path.target, problem.lower, problem.upper):
            assert decision.mode in ("C", "C+orientation"), (d[0], decision.mode)
    assert checked >= 40  # attainable over most of the ramp


def test_relative_tolerance_is_the_issue_s():
    assert REL == 1e-6
