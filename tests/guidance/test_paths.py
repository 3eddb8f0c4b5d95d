import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import quad

from varact.guidance.paths import (
    Arc,
    Circle,
    Composite,
    Line,
    Parametric,
    Spline,
    seed_test_curve,
)


def test_line_exact():
    line = Line((1.0, 2.0), (4.0, 6.0))
    assert line.length == pytest.approx(5.0, abs=1e-15)
    p = line.evaluate(2.5)
    assert (p.x, p.y) == pytest.approx((2.5, 4.0), abs=1e-15)
    assert p.heading == pytest.approx(math.atan2(4, 3), abs=1e-15)
    assert p.curvature == 0.0 and p.curvature_rate == 0.0
    assert not line.closed


def test_open_path_does_not_extrapolate():
    line = Line((0, 0), (10, 0))
    with pytest.raises(ValueError, match="open path"):
        line.evaluate(10.5)
    with pytest.raises(ValueError):
        line.evaluate(-0.1)
    assert line.evaluate(10.0 + 1e-12).x == pytest.approx(10.0)


@pytest.mark.parametrize("clockwise", [False, True])
def test_circle_exact_and_wraps(clockwise):
    circle = Circle((2.0, -1.0), 3.0, start_angle=0.3, clockwise=clockwise)
    sign = -1.0 if clockwise else 1.0
    assert circle.closed and circle.length == pytest.approx(6 * math.pi)
    for s in [0.0, 1.0, 7.5, 18.0]:
        polar = 0.3 + sign * s / 3.0
        p = circle.evaluate(s)
        assert (p.x, p.y) == pytest.approx((2 + 3 * math.cos(polar), -1 + 3 * math.sin(polar)),
                                           abs=1e-12)
        assert p.heading == pytest.approx(polar + sign * math.pi / 2, abs=1e-12)
        assert p.curvature == pytest.approx(sign / 3.0, abs=1e-15)
    # next lap: same point, heading continued by 2 pi
    a, b = circle.evaluate(1.0), circle.evaluate(1.0 + circle.length)
    assert (b.x, b.y) == pytest.approx((a.x, a.y), abs=1e-12)
    assert b.heading - a.heading == pytest.approx(sign * 2 * math.pi, abs=1e-12)


def test_arc_from_tangent():
    arc = Arc.from_tangent((1.0, 1.0), math.pi / 2, 2.0, -math.pi / 2)  # north, turning right
    start, end = arc.evaluate(0.0), arc.evaluate(arc.length)
    assert (start.x, start.y, start.heading) == pytest.approx((1, 1, math.pi / 2), abs=1e-14)
    assert (end.x, end.y, end.heading) == pytest.approx((3, 3, 0.0), abs=1e-14)
    assert arc.curvature(1.0) == pytest.approx(-0.5)
    assert arc.length == pytest.approx(math.pi)


def test_composite_stadium():
    track = Composite.build((0, 0), 0.0, [("line", 20), ("arc", 5, math.pi), ("line", 20),
                                          ("arc", 5, math.pi)])
    assert track.closed
    assert track.length == pytest.approx(40 + 10 * math.pi)
    p = track.evaluate(20 + 5 * math.pi / 2)  # middle of the first arc
    assert (p.x, p.y, p.heading, p.curvature) == pytest.approx((25, 5, math.pi / 2, 0.2),
                                                              abs=1e-12)
    p = track.evaluate(30 + 5 * math.pi)  # middle of the second line, heading pi
    assert (p.x, p.y, p.heading, p.curvature) == pytest.approx((10, 10, math.pi, 0.0), abs=1e-12)
    headings = track.sample(2001).heading
    assert np.all(np.diff(headings) >= -1e-12)  # unwrapped, continuous, monotone
    assert headings[-1] - headings[0] == pytest.approx(2 * math.pi)
    assert track.evaluate(track.length + 1.0).heading == pytest.approx(2 * math.pi, abs=1e-12)


def test_composite_rejects_bad_joints():
    with pytest.raises(ValueError, match="at least one"):
        Composite([])
    with pytest.raises(ValueError, match="G1"):
        Composite([Line((0, 0), (1, 0)), Line((1, 0), (1, 1))])
    with pytest.raises(ValueError, match="end to end"):
        Composite([Line((0, 0), (1, 0)), Line((1.5, 0), (3, 0))])
    with pytest.raises(ValueError, match="closed"):
        Composite([Line((0, 0), (1, 0))], closed=True)
    # a joint whose headings differ by 2 pi is accepted and unwrapped
    joined = Composite([Line((0, 0), (1, 0)), Arc.from_tangent((1, 0), 2 * math.pi, 1, 1.0)])
    assert joined.heading(1.5) == pytest.approx(0.5)


def _closed_form(t):
    xd, yd = -14 * math.sin(t), 12.6 * math.cos(0.9 * t)
    xdd, ydd = -14 * math.cos(t), -11.34 * math.sin(0.9 * t)
    return (xd * ydd - yd * xdd) / math.hypot(xd, yd) ** 3


def test_lissajous_curvature_against_closed_form():
    exact = seed_test_curve()
    numeric = seed_test_curve(exact_derivatives=False)
    text = Parametric("5 + 14*cos(t)", "5 + 14*sin(0.9*t)", (0.0, 4 * math.pi))
    assert numeric.length == pytest.approx(exact.length, rel=1e-12)
    for s in np.linspace(0, exact.length, 37):
        t = exact.parameter_at(s)
        kappa = _closed_form(t)
        for path in (exact, numeric, text):
            assert path.curvature(s) == pytest.approx(kappa, rel=1e-6)
        p = exact.evaluate(s)
        assert (p.x, p.y) == pytest.approx((5 + 14 * math.cos(t), 5 + 14 * math.sin(0.9 * t)),
                                           abs=1e-12)


def test_lissajous_curvature_rate_by_finite_differences():
    path = seed_test_curve(exact_derivatives=False)
    h = 1e-3
    for s in np.linspace(1, path.length - 1, 15):
        fd = (path.curvature(s + h) - path.curvature(s - h)) / (2 * h)
        assert path.curvature_rate(s) == pytest.approx(fd, rel=1e-4, abs=1e-7)
        fd_heading = (path.heading(s + h) - path.heading(s - h)) / (2 * h)
        assert path.curvature(s) == pytest.approx(fd_heading, rel=1e-5, abs=1e-8)


@settings(max_examples=60, deadline=None)
@given(st.floats(0.0, 1.0))
def test_arc_length_reparametrisation(fraction):
    path = seed_test_curve()
    s = fraction * path.length
    t = path.parameter_at(s)

    def speed(tau):
        return math.hypot(14 * math.sin(tau), 12.6 * math.cos(0.9 * tau))

    arc, _ = quad(speed, 0.0, t, epsabs=1e-13, epsrel=1e-13, limit=200)
    assert abs(arc - s) < 1e-8 * path.length


def test_parametric_rejects_cusps_and_bad_expressions():
    with pytest.raises(ValueError, match="cusp"):
        Parametric(lambda t: t**3, lambda t: t**2, (-1.0, 1.0))
    with pytest.raises(ValueError):
        Parametric("__import__('os').system('true')", "t", (0, 1))
    with pytest.raises(ValueError, match="numpy"):
        Parametric("foo(t)", "t", (0, 1))
    with pytest.raises(ValueError):
        seed_test_curve(t_end=6 * math.pi)


def test_parametric_closed_detection():
    circle = Parametric("3*cos(t)", "3*sin(t)", (0, 2 * math.pi))
    assert circle.closed
    assert circle.length == pytest.approx(6 * math.pi, rel=1e-13)
    assert circle.curvature(4.0) == pytest.approx(1 / 3, rel=1e-8)
    assert circle.evaluate(circle.length + 1).heading == pytest.approx(
        circle.heading(1.0) + 2 * math.pi, abs=1e-9)


def test_spline_curvature_continuous_and_close_to_circle():
    angles = np.linspace(0, 2 * math.pi, 25, endpoint=False)
    ring = Spline(np.c_[10 * np.cos(angles), 10 * np.sin(angles)], closed=True)
    assert ring.closed
    assert ring.length == pytest.approx(20 * math.pi, rel=1e-4)
    samples = ring.sample(np.linspace(0, ring.length, 20001))
    assert np.allclose(samples.curvature, 0.1, rtol=2e-2)
    step = samples.s[1] - samples.s[0]
    jumps = np.abs(np.diff(samples.curvature))
    assert jumps.max() <= 2 * np.abs(samples.curvature_rate).max() * step
    # open spline through wiggly points: curvature continuous (jumps shrink with the step)
    x = np.linspace(0, 30, 12)
    wiggle = Spline(np.c_[x, 3 * np.sin(x / 4)])
    fine = wiggle.sample(np.linspace(0, wiggle.length, 30001))
    step = fine.s[1] - fine.s[0]
    assert np.abs(np.diff(fine.curvature)).max() <= 2 * np.abs(fine.curvature_rate).max() * step


def test_project_finds_closest_point():
    circle = Circle((0, 0), 5.0)
    s = circle.project(10 * math.cos(1.0), 10 * math.sin(1.0))
    assert s == pytest.approx(5.0, abs=1e-6)
    line = Line((0, 0), (10, 0))
    assert line.project(3.0, 4.0) == pytest.approx(3.0, abs=1e-6)
    assert line.project(-3.0, 4.0) == 0.0
