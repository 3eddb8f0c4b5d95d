import numpy as np
import pytest

from varact.plant import (
    ActuatorModel,
    CallableEfficiency,
    RampEfficiency,
    SpeedDependentEfficiency,
    StepEfficiency,
    Thruster,
    VehicleEfficiency,
    crab3,
    supply_vessel,
)


@pytest.fixture
def model():
    return ActuatorModel([
        Thruster(0, 0, 0, f_min=-6.0, f_max=10.0, dead_zone=1.0, rate_limit=20.0),
        Thruster(0, 1, 0, f_min=-4.0, f_max=4.0),
    ])


def test_saturation_with_asymmetric_limits(model):
    out = model.apply([12.0, -5.0])
    np.testing.assert_array_equal(out.thrust, [10.0, -4.0])
    np.testing.assert_array_equal(out.saturated, [True, True])
    out = model.apply([-7.0, 3.0])
    np.testing.assert_array_equal(out.thrust, [-6.0, 3.0])
    np.testing.assert_array_equal(out.saturated, [True, False])


def test_exact_limits_are_not_saturation(model):
    out = model.apply([10.0, -4.0])
    np.testing.assert_array_equal(out.thrust, [10.0, -4.0])
    assert not out.saturated.any()
    out = model.apply([-6.0, 4.0])
    assert not out.saturated.any()


def test_dead_zone_including_its_boundary(model):
    out = model.apply([0.999, 0.0])
    assert out.thrust[0] == 0.0 and out.in_dead_zone[0]
    out = model.apply([-0.5, 0.0])
    assert out.thrust[0] == 0.0 and out.in_dead_zone[0]
    out = model.apply([1.0, 0.0])  # |command| = dead zone: outside the open band
    assert out.thrust[0] == 1.0 and not out.in_dead_zone[0]
    out = model.apply([0.0, 0.0])  # zero is not "in the dead zone"
    assert not out.in_dead_zone.any()


def test_rate_limit_against_previous(model):
    previous = np.array([2.0, 0.0])
    out = model.apply([9.0, 4.0], previous=previous, dt=0.1)  # 20 N/s * 0.1 s = 2 N
    np.testing.assert_allclose(out.thrust, [4.0, 4.0])
    np.testing.assert_array_equal(out.rate_limited, [True, False])
    out = model.apply([4.0, 0.0], previous=previous, dt=0.1)  # exactly the allowed step
    np.testing.assert_allclose(out.thrust, [4.0, 0.0])
    assert not out.rate_limited.any()
    out = model.apply([-6.0, 0.0], previous=previous, dt=0.1)
    assert out.thrust[0] == pytest.approx(0.0)


def test_rate_limit_needs_dt(model):
    with pytest.raises(TypeError, match="dt"):
        model.apply([1.0, 1.0], previous=[0.0, 0.0])


def test_efficiency_scales_and_zero_kills(model):
    out = model.apply([5.0, -2.0], efficiency=[0.0, 0.5])
    np.testing.assert_array_equal(out.thrust, [5.0, -2.0])
    np.testing.assert_array_equal(out.effective, [0.0, -1.0])


def test_step_and_ramp_schedules_at_boundaries():
    step = StepEfficiency(time=20.0, value=0.0)
    assert step(19.999) == 1.0 and step(20.0) == 0.0 and step(100.0) == 0.0
    ramp = RampEfficiency(t0=10.0, t1=20.0, v0=1.0, v1=0.0)
    assert ramp(10.0) == 1.0 and ramp(15.0) == pytest.approx(0.5) and ramp(20.0) == 0.0
    assert ramp(0.0) == 1.0 and ramp(30.0) == 0.0


def test_speed_dependent_efficiency():
    schedule = SpeedDependentEfficiency(critical_speed=4.0, minimum=0.1)
    state = np.zeros(6)
    assert schedule(0.0, state) == 1.0
    state[3] = -2.0
    assert schedule(0.0, state) == pytest.approx(0.5)
    state[3] = 3.8
    assert schedule(0.0, state) == pytest.approx(0.1)
    with pytest.raises(ValueError, match="state"):
        schedule(0.0, None)


def test_vehicle_efficiency_combines_and_lists_events():
    efficiency = VehicleEfficiency(3, {
        0: StepEfficiency(time=20.0, value=0.0),
        2: RampEfficiency(t0=5.0, t1=15.0, v0=1.0, v1=0.2),
        1: CallableEfficiency(lambda t, s: 0.9, events=[7.5], depends_on_state=False),
    })
    np.testing.assert_allclose(efficiency(10.0, None), [1.0, 0.9, 0.6])
    np.testing.assert_allclose(efficiency(30.0, None), [0.0, 0.9, 0.2])
    events = efficiency.events()
    assert [(e.time, e.thruster) for e in events] == [(5.0, 2), (7.5, 1), (15.0, 2),
                                                       (20.0, 0)]
    assert events[-1].description.startswith("T1: ") and events[-1].value == 0.0
    named = efficiency.events(["bow", "stern", "port"])
    assert named[-1].description.startswith("bow: ")
    assert not efficiency.depends_on_state


def test_supply_vessel_tunnels_weaken_with_speed():
    vessel = supply_vessel()
    slow = vessel.actuation_matrix(0.0, np.array([0, 0, 0, 0.0, 0, 0]))
    fast = vessel.actuation_matrix(0.0, np.array([0, 0, 0, 4.5, 0, 0]))
    np.testing.assert_allclose(slow, vessel.geometry)
    np.testing.assert_array_equal(fast[:, :4], 0.0)
    np.testing.assert_allclose(fast[:, 4:], vessel.geometry[:, 4:])
    assert vessel.efficiency.depends_on_state


def test_vehicle_derivative_uses_efficiency():
    vehicle = crab3().with_efficiency({0: StepEfficiency(time=1.0, value=0.0)})
    state = np.zeros(6)
    forces = np.array([1.0, 0.0, 0.0])  # only the thruster that is lost at t = 1
    before = vehicle.derivative(0.5, state, forces)
    after = vehicle.derivative(1.5, state, forces)
    np.testing.assert_allclose(before[3:], vehicle.geometry[:, 0])  # m = J = 1
    np.testing.assert_array_equal(after[3:], 0.0)
