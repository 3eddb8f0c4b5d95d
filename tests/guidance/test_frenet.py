"""Error derivatives and approach-angle rates against finite differences of a trajectory."""

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from varact.guidance import (
    ApproachAngle,
    Circle,
    VirtualTarget,
    error_accelerations,
    seed_test_curve,
    target_acceleration,
    wrap_angle,
)

# a prescribed, smooth body motion (u, v, r) and its derivatives


def body(t):
    u = 1.0 + 0.3 * math.sin(0.7 * t)
    v = 0.4 * math.cos(0.5 * t)
    r = 0.2 * math.sin(0.3 * t) + 0.05
    du = 0.21 * math.cos(0.7 * t)
    dv = -0.2 * math.sin(0.5 * t)
    return u, v, r, du, dv


def trajectory(target, x0, s0, t_end):
    def rhs(t, z):
        x, y, theta, s = z
        u, v, r, _, _ = body(t)
        state = np.array([x, y, theta, u, v, r])
        c, sn = math.cos(theta), math.sin(theta)
        return [u * c - v * sn, u * sn + v * c, r, target.rate(state, s)]

    return solve_ivp(rhs, (0.0, t_end), [*x0, s0], method="DOP853", rtol=1e-12, atol=1e-12,
                     dense_output=True)


def analytic(target, approach, solution, t):
    x, y, theta, s = solution.sol(t)
    u, v, r, du, dv = body(t)
    state = np.array([x, y, theta, u, v, r])
    e = target.errors(state, s)
    nu = e.nu
    nu_dot = (u * du + v * dv) / nu
    beta_dot = (u * dv - v * du) / nu**2
    psi_dot = r + beta_dot - e.kappa * e.s_dot
    s_ddot = target_acceleration(nu, nu_dot, e.psi, psi_dot, e.s1_dot, target.k_s)
    s1_ddot, y1_ddot = error_accelerations(nu, nu_dot, e.psi, psi_dot, e.s1, e.y1, e.s1_dot,
                                           e.y1_dot, e.kappa, e.dkappa, e.s_dot, s_ddot)
    delta = approach.rates(e.y1, e.y1_dot, y1_ddot)
    return {
        "s": (s, e.s_dot, s_ddot),
        "s1": (e.s1, e.s1_dot, s1_ddot),
        "y1": (e.y1, e.y1_dot, y1_ddot),
        "psi": (e.psi, psi_dot, None),
        "delta": delta,
    }


def central(f, t, h):
    """First and second derivative by 4th-order central differences."""
    values = [f(t + k * h) for k in (-2, -1, 0, 1, 2)]
    first = (values[0] - 8 * values[1] + 8 * values[3] - values[4]) / (12 * h)
    second = (-values[0] + 16 * values[1] - 30 * values[2] + 16 * values[3] - values[4]) / (
        12 * h * h)
    return first, second


@pytest.mark.parametrize("path", [Circle((0, 0), 8.0), seed_test_curve()],
                         ids=["circle", "lissajous"])
def test_error_derivatives_match_finite_differences(path):
    target = VirtualTarget(path, k_s=0.8)
    approach = ApproachAngle(theta_a=1.2, k_delta=0.6)
    start = path.evaluate(20.0)
    x0 = (start.x + 1.5, start.y - 2.0, start.heading + 0.4)
    solution = trajectory(target, x0, 20.0, 20.0)
    h = 1e-2
    worst = 0.0
    for t in np.linspace(1.0, 19.0, 10):
        values = analytic(target, approach, solution, t)
        for key, (_, first, second) in values.items():
            def f(tau, key=key):
                return analytic(target, approach, solution, tau)[key][0]
            if key == "psi":
                base = f(t)

                def f(tau, base=base):  # noqa: F811 - unwrap near t
                    return base + wrap_angle(analytic(target, approach, solution, tau)["psi"][0]
                                             - base)
            fd1, fd2 = central(f, t, h)
            assert first == pytest.approx(fd1, abs=2e-6), (key, t)
            worst = max(worst, abs(first - fd1))
            if second is not None:
                assert second == pytest.approx(fd2, abs=5e-5), (key, t)
    assert worst < 2e-6


def test_approach_angle_rates_against_finite_differences():
    approach = ApproachAngle(theta_a=0.8, k_delta=1.7)

    def y1(t):
        return 2.0 * math.sin(0.9 * t) + 0.3 * t

    for t in np.linspace(0, 5, 11):
        y, dy = y1(t), 1.8 * math.cos(0.9 * t) + 0.3
        ddy = -1.62 * math.sin(0.9 * t)
        delta, ddelta, dddelta = approach.rates(y, dy, ddy)
        fd1, fd2 = central(lambda tau: approach(y1(tau)), t, 1e-3)
        assert delta == pytest.approx(-0.8 * math.tanh(1.7 * y))
        assert ddelta == pytest.approx(fd1, abs=1e-9)
        assert dddelta == pytest.approx(fd2, abs=1e-6)
    assert approach(5.0) * 5.0 < 0 and approach(0.0) == 0.0


@pytest.mark.parametrize("bad", [dict(theta_a=0.0), dict(theta_a=2.0), dict(k_delta=-1.0),
                                 dict(theta_a=float("nan"))])
def test_approach_angle_validation(bad):
    with pytest.raises(ValueError):
        ApproachAngle(**bad)
