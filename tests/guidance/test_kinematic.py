"""Kinematic checks of the virtual-target law (perfect inner loop)."""

import math

import numpy as np
from scipy.integrate import solve_ivp

from varact.guidance import ApproachAngle, KinematicCourseLaw, Line, VirtualTarget, lyapunov

LINE = Line((-50.0, 0.0), (500.0, 0.0))


def point_vehicle(course_rate, x0, y0, psi0, nu=1.0, t_end=40.0, k_s=1.0):
    """Point vehicle at constant speed nu with a commanded course rate (unwrapped psi)."""
    target = VirtualTarget(LINE, k_s=k_s)
    s0 = LINE.project(x0, y0)

    def rhs(t, z):
        x, y, psi, s = z  # the line heading is 0, so psi is the course itself
        state = np.array([x, y, psi, nu, 0.0, 0.0])
        e = target.errors(state, s)
        return [nu * math.cos(psi), nu * math.sin(psi), course_rate(nu, psi, e), e.s_dot]

    times = np.linspace(0.0, t_end, 4001)
    solution = solve_ivp(rhs, (0.0, t_end), [x0, y0, psi0, s0], method="DOP853", rtol=1e-11,
                         atol=1e-12, t_eval=times)
    assert solution.success
    return target, solution


def frenet(target, z):
    x, y, psi, s = z
    e = target.errors(np.array([x, y, psi, 1.0, 0.0, 0.0]), s)
    return e


def test_point_vehicle_with_first_order_course_law_converges():
    approach = ApproachAngle(theta_a=math.pi / 2, k_delta=1.0)
    k_psi = 2.0

    def course_rate(nu, psi, e):
        delta, delta_dot, _ = approach.rates(e.y1, e.y1_dot)
        return delta_dot + k_psi * (delta - psi)

    target, solution = point_vehicle(course_rate, 0.0, 5.0, 0.0)
    final = frenet(target, solution.y[:, -1])
    assert abs(final.y1) < 1e-4 and abs(final.s1) < 1e-4
    assert abs(solution.y[2, -1]) < 1e-4


def test_unicycle_facing_backwards_converges_and_lyapunov_never_increases():
    law = KinematicCourseLaw(ApproachAngle(theta_a=math.pi / 2, k_delta=1.0), gamma=1.0, k2=1.0)

    def course_rate(nu, psi, e):
        return law.course_rate(nu, psi, e.y1, e.y1_dot)

    target, solution = point_vehicle(course_rate, 0.0, 5.0, math.pi - 0.05, t_end=60.0)
    values = []
    for z in solution.y.T:
        e = frenet(target, z)
        values.append(lyapunov(e.s1, e.y1, z[2], law.approach(e.y1), law.gamma))
    values = np.array(values)
    assert np.diff(values).max() <= 1e-9
    assert values[0] > 10.0 and values[-1] < 1e-6
    final = frenet(target, solution.y[:, -1])
    assert abs(final.y1) < 1e-3 and abs(final.s1) < 1e-3
    # it turned around: the course converged to 0 or to 2 pi (same direction)
    assert abs(math.remainder(solution.y[2, -1], 2 * math.pi)) < 1e-3


def test_lyapunov_check_can_fail():
    """Without the cross term of eq. 5 (eq. 14 alone) L of eq. 6 does increase somewhere."""
    approach = ApproachAngle(theta_a=math.pi / 2, k_delta=1.0)

    def course_rate(nu, psi, e):
        delta, delta_dot, _ = approach.rates(e.y1, e.y1_dot)
        return delta_dot + 0.5 * (delta - psi)

    # heading away from the path: y1 nu sin(psi) > 0 is not compensated
    target, solution = point_vehicle(course_rate, 0.0, 5.0, 1.0, t_end=30.0)
    values = []
    for z in solution.y.T:
        e = frenet(target, z)
        values.append(lyapunov(e.s1, e.y1, z[2], approach(e.y1), 100.0))
    assert np.diff(values).max() > 1e-6
