"""Closed-loop hardening (issue 11, item 13): bad guidance output, absurd control rates, L1."""

from __future__ import annotations

import dataclasses
import math
from importlib import resources

import numpy as np
import pytest

from varact.errors import ValidationError
from varact.guidance import Circle, OrientationTarget, PathFollower
from varact.plant import crab3
from varact.sim import simulate
from varact.sim.scenario import load_scenario


class _HeadingSensorLost(OrientationTarget):
    """A heading reference that becomes NaN at ``t_lost`` (a lost sensor feeding it)."""

    def __init__(self, t_lost: float):
        self.t_lost = t_lost

    def reference(self, context):
        if context.t >= self.t_lost:
            return math.nan, 0.0, 0.0
        return 0.5, 0.0, 0.0


def test_non_finite_guidance_target_ends_the_run_with_a_diverged_event():
    vehicle = crab3()
    follower = PathFollower(Circle((0.0, 0.0), 10.0), vehicle.dynamics,
                            orientation=_HeadingSensorLost(2.0))
    result = simulate(vehicle, None, follower, "qp", initial_state=[0, -9, 0, 0.5, 0, 0],
                      duration=5.0, control_rate=100.0)
    diverged = result.events_of("diverged")
    assert len(diverged) == 1 and diverged[0].time == pytest.approx(2.0)
    assert "non-finite" in diverged[0].description
    assert result.metrics["diverged"] and result.metrics["stopped"] == "diverged"
    frame = result.timeseries
    assert frame.t.iloc[-1] == pytest.approx(2.0)
    commands = result.commands()
    assert np.isfinite(commands).all()
    # the last command ramps towards zero from the previous one, within the rate limits
    step = vehicle.rate_limits * result.dt
    last, before = commands[-1], commands[-2]
    assert (np.abs(last) <= np.abs(before)).all() and (np.abs(last - before) <= step + 1e-12).all()
    assert np.allclose(last, np.clip(0.0, before - step, before + step))


@pytest.mark.parametrize("rate", [0.01, 0.0166])
def test_control_period_longer_than_the_run_is_refused(rate):
    vehicle = crab3()
    with pytest.raises(ValidationError, match="control_rate"):
        simulate(vehicle, Circle((0.0, 0.0), 10.0), "auto", "qp",
                 initial_state=[0, -9, 0, 0.5, 0, 0], duration=60.0, control_rate=rate)


def test_a_run_that_is_not_a_whole_number_of_periods_is_refused():
    # 0.02 Hz over 60 s would be one 50 s step: 10 s of the run silently lost
    with pytest.raises(ValidationError, match="duration"):
        simulate(crab3(), Circle((0.0, 0.0), 10.0), "auto", "qp",
                 initial_state=[0, -9, 0, 0.5, 0, 0], duration=60.0, control_rate=0.02)


def test_control_period_equal_to_the_run_is_one_step():
    vehicle = crab3()
    result = simulate(vehicle, Circle((0.0, 0.0), 10.0), "auto", "pinv-zeta",
                      initial_state=[0, -9, 0, 0.5, 0, 0], duration=2.0, control_rate=0.5)
    assert len(result.timeseries) == 1 and result.dt == 2.0


@pytest.mark.slow
def test_supply_vessel_hqp_with_l1_effort_converges_like_without():
    # base: 14.5 m off with 1997 of 2000 steps task_infeasible (the L1 effort entered hqp's
    # residual stages); the residual stages no longer see the effort
    path = resources.files("varact") / "scenarios" / "supply-vessel.toml"
    scenario = dataclasses.replace(load_scenario(path), effort_linear=0.5)
    result = scenario.run("hqp", progress=False)
    frame = result.timeseries
    assert abs(frame.y1.iloc[-1]) < 0.5  # the scenario's settle threshold
    assert (frame.alloc_status == "task_infeasible").mean() < 0.5
