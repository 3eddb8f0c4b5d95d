"""Law C with ideal (exact) acceleration tracking."""

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from varact.guidance import (
    AlongPath,
    ApproachAngle,
    Circle,
    FacePoint,
    FixedHeading,
    LawC,
    Line,
    SpeedReference,
    Task,
    TaskStack,
    VirtualTarget,
    wrap_angle,
)


def body_accelerations(stack: TaskStack, free_yaw: float = 0.0):
    """Solve the task rows exactly (the stack is square with orientation, else add r_dot)."""
    rows = [task.S for task in stack]
    targets = [task.target for task in stack]
    if "orientation" not in stack.names:
        rows.append(np.array([[0.0, 0.0, 1.0]]))
        targets.append(np.array([free_yaw]))
    return np.linalg.solve(np.vstack(rows), np.concatenate(targets))


def closed_loop(law, state0, t_end, times=None):
    def rhs(t, z):
        state, s = z[:6], z[6]
        stack = law.tasks(t, state, s)
        du, dv, dr = body_accelerations(stack, free_yaw=0.1 * math.sin(t))
        x, y, theta, u, v, r = state
        c, sn = math.cos(theta), math.sin(theta)
        return [u * c - v * sn, u * sn + v * c, r, du, dv, dr, stack.errors.s_dot]

    s0 = law.target.start(state0)
    solution = solve_ivp(rhs, (0.0, t_end), [*state0, s0], method="DOP853", rtol=1e-10,
                         atol=1e-10, t_eval=times, dense_output=True)
    assert solution.success
    return solution


def test_speed_and_course_error_follow_their_first_order_laws():
    line = Line((-20.0, 0.0), (400.0, 0.0))
    law = LawC(VirtualTarget(line, k_s=1.0), speed=1.0, k_nu=2.0, k_psi=2.0,
               approach=ApproachAngle(math.pi / 2, 1.0))
    state0 = np.array([0.0, 5.0, 0.3, 0.5, 0.0, 0.0])
    times = np.linspace(0, 15, 301)
    solution = closed_loop(law, state0, 15.0, times)
    nu = np.hypot(solution.y[3], solution.y[4])
    expected_nu = 1.0 - (1.0 - 0.5) * np.exp(-2.0 * times)
    assert np.abs(nu - expected_nu).max() < 1e-3
    gaps = []
    for z in solution.y.T:
        stack = law.tasks(0.0, z[:6], z[6])
        gaps.append(stack.errors.psi - stack.info["delta"])
    gaps = np.array(gaps)
    expected = gaps[0] * np.exp(-2.0 * times)
    assert np.abs(gaps - expected).max() < 1e-3
    final = law.tasks(15.0, solution.y[:6, -1], solution.y[6, -1]).errors
    assert abs(final.y1) < 0.05


def test_orientation_fixed_heading_converges_while_following_a_circle():
    circle = Circle((0.0, 0.0), 10.0)
    law = LawC(VirtualTarget(circle), speed=1.0, orientation=FixedHeading(0.7), k1=2.0, k0=1.0)
    state0 = np.array([12.0, -3.0, 0.0, 0.2, 0.1, 0.0])
    solution = closed_loop(law, state0, 40.0)
    final = solution.y[:, -1]
    stack = law.tasks(40.0, final[:6], final[6])
    assert abs(stack.errors.y1) < 1e-3 and abs(stack.errors.s1) < 1e-3
    assert abs(wrap_angle(final[2] - 0.7)) < 1e-3
    assert stack.names == ("speed", "course", "orientation")
    assert stack["orientation"].priority == 2 and stack["speed"].priority == 1


@pytest.mark.parametrize("orientation", [FacePoint((3.0, 4.0)), AlongPath(0.2)],
                         ids=["face-point", "along-path"])
def test_orientation_reference_derivatives_match_finite_differences(orientation):
    circle = Circle((0.0, 0.0), 10.0)
    law = LawC(VirtualTarget(circle), speed=1.0, orientation=orientation)
    state0 = np.array([12.0, -3.0, 1.0, 0.8, 0.1, 0.0])
    solution = closed_loop(law, state0, 12.0)

    def reference(t):
        z = solution.sol(t)
        return law.tasks(t, z[:6], z[6]).info["theta_d"]

    h = 1e-3
    for t in np.linspace(1.0, 11.0, 6):
        z = solution.sol(t)
        stack = law.tasks(t, z[:6], z[6])
        r = z[5]
        k1, k0 = law.k1, law.k0
        theta_d = stack.info["theta_d"]
        rate = (reference(t + h) - reference(t - h)) / (2 * h)
        accel = (reference(t + h) - 2 * theta_d + reference(t - h)) / h**2
        # r_dot_d = accel + k1 (rate - r) + k0 (theta_d - theta_m)
        expected = accel + k1 * (rate - r) + k0 * wrap_angle(theta_d - z[2])
        assert stack["orientation"].target[0] == pytest.approx(expected, abs=2e-5)


def test_rows_are_those_of_T_beta_and_speed_positive_at_rest():
    line = Line((0.0, 0.0), (100.0, 0.0))
    law = LawC(VirtualTarget(line), speed=1.5)
    stack = law.tasks(0.0, np.array([10.0, 3.0, 0.0, 0.6, 0.8, 0.1]), 10.0)
    beta = math.atan2(0.8, 0.6)
    assert stack["speed"].S == pytest.approx(np.array([[math.cos(beta), math.sin(beta), 0]]))
    assert stack["course"].S == pytest.approx(np.array([[-math.sin(beta), math.cos(beta), 0]]))
    at_rest = law.tasks(0.0, np.array([10.0, 3.0, 0.4, 0.0, 0.0, 0.0]), 10.0)
    assert at_rest["speed"].target[0] == pytest.approx(law.k_nu * 1.5)
    assert at_rest["course"].target[0] == 0.0
    # at rest the speed row points along the wanted course theta_c + delta (body frame)
    course = 0.0 + at_rest.info["delta"] - 0.4
    assert at_rest["speed"].S[0, :2] == pytest.approx([math.cos(course), math.sin(course)])


def test_end_of_open_path_stops():
    line = Line((0.0, 0.0), (5.0, 0.0))
    law = LawC(VirtualTarget(line, end="stop"))
    stack = law.tasks(0.0, np.array([6.0, 0.0, 0.0, 1.0, 0.0, 0.0]), 5.0)
    assert stack.finished and stack.errors.at_end and stack.errors.s_dot == 0.0
    hold = LawC(VirtualTarget(line, end="hold")).tasks(
        0.0, np.array([6.0, 0.0, 0.0, 1.0, 0.0, 0.0]), 5.0)
    assert not hold.finished and hold.errors.at_end


def test_speed_reference_function():
    reference = SpeedReference(function=lambda t: (1.0 + 0.1 * t, 0.1, 0.0))
    law = LawC(VirtualTarget(Line((0, 0), (50, 0))), speed=reference)
    stack = law.tasks(2.0, np.array([1.0, 0.0, 0.0, 1.0, 0.0, 0.0]), 1.0)
    assert stack["speed"].target[0] == pytest.approx(0.1 + 2.0 * 0.2)
    bad = LawC(VirtualTarget(Line((0, 0), (50, 0))),
               speed=SpeedReference(function=lambda t: (-1.0, 0.0, 0.0)))
    with pytest.raises(Exception, match="> 0"):
        bad.tasks(0.0, np.array([1.0, 0.0, 0.0, 1.0, 0.0, 0.0]), 1.0)


@pytest.mark.parametrize("kwargs", [dict(k_nu=-1.0), dict(k_psi=0.0), dict(k1=-2.0),
                                    dict(speed=0.0), dict(speed=float("nan"))])
def test_bad_gains_raise_value_error(kwargs):
    with pytest.raises(ValueError):
        LawC(VirtualTarget(Line((0, 0), (10, 0))), **kwargs)


def test_bad_state_raises_value_error():
    law = LawC(VirtualTarget(Line((0, 0), (10, 0))))
    with pytest.raises(ValueError, match="state"):
        law.tasks(0.0, np.array([0.0, np.nan, 0.0, 1.0, 0.0, 0.0]), 1.0)
    with pytest.raises(ValueError, match="state"):
        law.tasks(0.0, [0.0, 0.0, 0.0], 1.0)
    with pytest.raises(ValueError):
        VirtualTarget(Line((0, 0), (10, 0)), k_s=-1.0)
    with pytest.raises(ValueError):
        VirtualTarget(Line((0, 0), (10, 0)), end="wrap")


def test_task_validation():
    with pytest.raises(ValueError):
        Task("x", np.ones((1, 2)), [0.0])
    with pytest.raises(ValueError):
        Task("x", np.ones((1, 3)), [0.0, 1.0])
    with pytest.raises(ValueError):
        Task("x", np.ones((1, 3)), [np.nan])
    with pytest.raises(ValueError):
        Task("x", np.ones((1, 3)), [0.0], priority=-1)
    with pytest.raises(ValueError):
        Task("x", np.ones((1, 3)), [0.0], weight=-1.0)
    task = Task("x", [1.0, 0.0, 0.0], 2.0)
    assert task.S.shape == (1, 3) and task.residual([3.0, 0, 0]) == pytest.approx([1.0])
