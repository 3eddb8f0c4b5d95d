"""The step's cheap input checks: what a caller hands over every period is still checked.

The step skips the full validation of ``d`` while its bytes equal the last step's and reuses
the decision and the actuation matrix then; an array changed in place, a bad value after good
steps, or a bad time must still be seen.
"""

import math

import numpy as np
import pytest

from varact.control import Controller
from varact.errors import ValidationError
from varact.guidance import Circle, FixedHeading, PathFollower
from varact.plant import crab3

START = np.array([-4.0, -12.0, 0.0, 0.5, 0.0, 0.0])


def _controller():
    vehicle = crab3()
    follower = PathFollower(Circle((0.0, 0.0), 10.0), vehicle.dynamics,
                            orientation=FixedHeading(math.pi / 4))
    return Controller(vehicle, follower, "qp")


def test_an_efficiency_buffer_changed_in_place_is_a_new_actuation():
    reused, fresh = _controller(), _controller()
    d = np.ones(3)
    for k in range(3):
        reused.step(0.01 * k, START, d)
        fresh.step(0.01 * k, START, np.ones(3))
    d[0] = 0.0  # the caller's buffer, written in place
    lost = np.array([0.0, 1.0, 1.0])
    out = reused.step(0.03, START, d)
    expected = fresh.step(0.03, START, lost)
    assert out.law == expected.law != "C+orientation"
    assert np.array_equal(out.forces, expected.forces)


def test_bad_values_after_good_steps_are_refused_with_the_parameter_named():
    controller = _controller()
    d = np.ones(3)
    controller.step(0.0, START, d)
    bad_state = START.copy()
    bad_state[4] = math.inf
    with pytest.raises(ValidationError, match="state"):
        controller.step(0.01, bad_state, d)
    d[1] = 1.5
    with pytest.raises(ValidationError, match=r"efficiency_estimate\[1\]"):
        controller.step(0.01, START, d)
    with pytest.raises(ValidationError, match="efficiency_estimate"):
        controller.step(0.01, START, np.ones((3, 1)))
    with pytest.raises(ValidationError, match="t"):
        controller.step(math.nan, START, np.ones(3))
    # integer arrays and numbers are accepted and give the same forces as floats
    a, b = _controller(), _controller()
    assert np.array_equal(a.step(0, [-4, -12, 0, 1, 0, 0], np.array([1, 1, 1])).forces,
                          b.step(0.0, np.array([-4.0, -12.0, 0.0, 1.0, 0.0, 0.0])).forces)


def test_values_kept_from_earlier_steps_do_not_change_with_later_steps():
    """The step refills its law C stack in place: what it returned before must not move."""
    fast = _controller()
    full = Controller(crab3(), PathFollower(Circle((0.0, 0.0), 10.0), crab3().dynamics,
                                            orientation=FixedHeading(math.pi / 4)), "qp",
                      records=True)
    kept, expected = [], []
    state = START.copy()
    for k in range(40):
        state = state + np.array([0.02, 0.01, 0.005, 0.0, 0.003, 0.001])  # a moving state
        out = fast.step(0.01 * k, state, np.ones(3))
        reference = full.step(0.01 * k, state, np.ones(3))
        kept.append((out.tasks, out.info, out.errors, out.forces))
        expected.append((np.concatenate([task.target for task in reference.stack]),
                         dict(reference.info), reference.errors, reference.forces.copy(),
                         reference.tasks.residuals.copy()))
    for (values, info, errors, forces), (target, info_ref, errors_ref, forces_ref,
                                          residuals) in zip(kept, expected, strict=True):
        assert np.array_equal(values.target, target)
        assert info == info_ref and errors == errors_ref
        # the records path builds its problem anew: the same numbers up to round-off
        np.testing.assert_allclose(values.residuals, residuals, rtol=0, atol=1e-12)
        np.testing.assert_allclose(forces, forces_ref, rtol=0, atol=1e-12)


def test_a_model_with_a_float_twin_of_its_bias_gives_the_same_forces():
    """With ``bias_terms`` defined next to ``bias`` the step uses it (the plant's rule)."""
    calls = []
    model = crab3().dynamics

    class Twin(type(model)):
        def bias(self, state):
            return super().bias(state)

        def bias_terms(self, u, v, r):
            calls.append((u, v, r))
            return tuple(super().bias(np.array([0.0, 0.0, 0.0, u, v, r])).tolist())

    twin = Twin.__new__(Twin)
    twin.__dict__.update(model.__dict__)
    vehicle = crab3()
    vehicle.dynamics = twin
    with_twin = Controller(vehicle, PathFollower(Circle((0.0, 0.0), 10.0), twin), "qp")
    plain = Controller(crab3(), PathFollower(Circle((0.0, 0.0), 10.0), model), "qp")
    state = np.array([-4.0, -12.0, 0.3, 0.5, 0.2, 0.1])
    for k in range(5):
        assert np.array_equal(with_twin.step(0.01 * k, state).forces,
                              plain.step(0.01 * k, state).forces)
    assert calls == [(0.5, 0.2, 0.1)] * 5
