import math

import numpy as np
import pytest
from matplotlib.figure import Figure
from matplotlib.path import Path as MplPath
from matplotlib.quiver import Quiver

from varact.errors import ValidationError
from varact.plant import crab3, supply_vessel, twin_propeller
from varact.viz import plot_trajectory
from varact.viz.trajectory import (
    auto_arrow_scale,
    body_scale_for,
    hull_outline,
    hull_size,
    pose_thrust_ratios,
)


def _patches(ax, gid):
    return [p for p in ax.patches if p.get_gid() == gid]


def _quivers(ax):
    return [c for c in ax.collections if isinstance(c, Quiver)]


def test_returns_figure_with_units_and_equal_aspect(result):
    fig = plot_trajectory(result)
    assert isinstance(fig, Figure)
    ax = fig.axes[0]
    assert ax.get_xlabel() == "x [m]" and ax.get_ylabel() == "y [m]"
    assert ax.get_aspect() == 1.0
    assert "qp" in ax.get_title()


def test_one_hull_and_n_thrusters_per_pose(result):
    fig = plot_trajectory(result, poses=5)
    ax = fig.axes[0]
    assert len(_patches(ax, "hull")) == 5
    thrusters = _patches(ax, "thruster") + _patches(ax, "thruster-lost")
    assert len(thrusters) == 5 * result.n_thrusters
    assert len(_quivers(ax)) == 5
    assert all(q.N == result.n_thrusters for q in _quivers(ax))


def test_lost_thrusters_greyed_and_crossed_after_the_fault(result, synth):
    times = [5.0, 15.0, 25.0, 35.0]
    ax = plot_trajectory(result, poses=times).axes[0]
    lost = _patches(ax, "thruster-lost")
    after = sum(t >= synth.FAULT_TIME for t in times)
    assert len(lost) == after
    crosses = [line for line in ax.lines if line.get_gid() == "lost-cross"]
    assert len(crosses) == after
    # the lost thruster sits where thruster synth.LOST is at those poses
    frame = result.timeseries
    thruster = result.vehicle.thrusters[synth.LOST]
    for patch, cross, t in zip(lost, crosses, [t for t in times if t >= synth.FAULT_TIME],
                               strict=True):
        row = frame.iloc[int(np.argmin(np.abs(frame["t"] - t)))]
        c, s = math.cos(row.theta_m), math.sin(row.theta_m)
        expected = (row.x + c * thruster.x - s * thruster.y,
                    row.y + s * thruster.x + c * thruster.y)
        assert np.allclose(patch.get_xy()[:4].mean(axis=0), expected)
        assert np.allclose([cross.get_xdata()[0], cross.get_ydata()[0]], expected)


def test_arrow_lengths_proportional_to_thrust_and_along_the_thruster(result):
    times = [2.0, 11.0, 27.0]
    ax = plot_trajectory(result, poses=times, body_scale=1.0, arrow_scale=1.0).axes[0]
    frame = result.timeseries
    vehicle = result.vehicle
    a = hull_size(vehicle)
    for quiver, t in zip(_quivers(ax), times, strict=True):
        row = frame.iloc[int(np.argmin(np.abs(frame["t"] - t)))]
        u, v = np.asarray(quiver.U), np.asarray(quiver.V)
        for i, thruster in enumerate(vehicle.thrusters):
            force = row[f"thrust_{i}"]
            limit = max(abs(thruster.f_min), thruster.f_max)
            assert math.hypot(u[i], v[i]) == pytest.approx(abs(force) / limit * a)
            angle = row.theta_m + thruster.angle
            direction = np.sign(force) * np.array([math.cos(angle), math.sin(angle)])
            assert np.allclose([u[i], v[i]], direction * abs(force) / limit * a)
    # the ratio of two arrows is the ratio of the thrusts
    q = _quivers(ax)[0]
    row = frame.iloc[int(np.argmin(np.abs(frame["t"] - times[0])))]
    lengths = np.hypot(q.U, q.V)
    assert lengths[0] / lengths[2] == pytest.approx(abs(row.thrust_0 / row.thrust_2))


def test_small_thrusts_get_magnified_arrows_and_a_note(synth):
    res = synth.make()
    for i in range(res.n_thrusters):
        res.timeseries[f"thrust_{i}"] *= 0.05  # at most 0.05 N of 2 N
    ax = plot_trajectory(res, poses=[3.0], body_scale=1.0).axes[0]
    (quiver,) = _quivers(ax)
    row = res.timeseries.iloc[30]
    ratio = np.abs(row[[f"thrust_{i}" for i in range(3)]].to_numpy(dtype=float)) / 2.0
    expected = auto_arrow_scale([float(np.max(np.abs(res.thrusts())[30] / 2.0))])
    assert expected > 1.0
    lengths = np.hypot(quiver.U, quiver.V)
    assert np.allclose(lengths, ratio * hull_size(res.vehicle) * expected)
    assert any(t.get_text() == f"thrust arrows x{expected:g}" for t in ax.texts)


def test_auto_arrow_scale_is_round_and_bounded():
    assert auto_arrow_scale([0.6, 0.4]) == 1.0
    assert auto_arrow_scale([0.0]) == 1.0
    assert auto_arrow_scale([]) == 1.0
    assert auto_arrow_scale([float("nan")]) == 1.0
    for ratio in (0.2, 0.05, 0.013, 0.0004):
        k = auto_arrow_scale([ratio, ratio])
        assert 0.2 <= k * ratio <= 0.5
        mantissa = k / 10 ** np.floor(np.log10(k))
        assert round(mantissa, 9) in (1.0, 2.0, 5.0)
    # a full-thrust transient caps the magnification (no arrow beyond 3 hull half-lengths)
    k = auto_arrow_scale([0.8, 0.05, 0.05, 0.05])
    assert 1.0 < k and 0.8 * k <= 3.0
    assert auto_arrow_scale([1.0, 0.01, 0.01]) == 2.0


def test_pose_thrust_ratios(result):
    thrust = np.array([[1.0, -0.5, 0.0], [np.nan, 0.2, -2.0]])
    assert np.allclose(pose_thrust_ratios(thrust, result.vehicle), [0.5, 1.0])


def test_effective_arrows_vanish_for_a_lost_thruster(result, synth):
    ax = plot_trajectory(result, poses=[30.0], effective=True, body_scale=1.0).axes[0]
    quiver = _quivers(ax)[0]
    assert math.hypot(quiver.U[synth.LOST], quiver.V[synth.LOST]) == 0.0
    ax = plot_trajectory(result, poses=[30.0], body_scale=1.0).axes[0]
    quiver = _quivers(ax)[0]
    assert math.hypot(quiver.U[synth.LOST], quiver.V[synth.LOST]) > 0.0


def test_fault_marked_on_the_track_at_the_event_time(result, synth):
    ax = plot_trajectory(result).axes[0]
    markers = [line for line in ax.lines if line.get_gid() == "fault-marker"]
    assert len(markers) == 1
    t = result.timeseries["t"].to_numpy()
    expected = (np.interp(synth.FAULT_TIME, t, result.timeseries["x"]),
                np.interp(synth.FAULT_TIME, t, result.timeseries["y"]))
    assert np.allclose([markers[0].get_xdata()[0], markers[0].get_ydata()[0]], expected)
    assert any("fault" in text.get_text() and "20" in text.get_text() for text in ax.texts)


def test_overlay_distinct_colours_and_legend_names_allocators(results):
    results[1].timeseries["x"] += 0.5  # distinct tracks (coinciding ones share the drawings)
    ax = plot_trajectory(results, poses=2).axes[0]
    tracks = [line for line in ax.lines if line.get_gid() == "track"]
    assert len(tracks) == 2
    assert tracks[0].get_color() != tracks[1].get_color()
    legend = [text.get_text() for text in ax.get_legend().get_texts()]
    assert legend == ["path", "pinv-zeta", "qp"]
    assert len(_patches(ax, "hull")) == 4
    # one path drawn, even if the results share it or not
    assert len([line for line in ax.lines if line.get_gid() == "path"]) == 2


def test_path_drawn_from_its_samples(result, synth):
    ax = plot_trajectory(result, path_samples=50).axes[0]
    (path,) = [line for line in ax.lines if line.get_gid() == "path"]
    assert len(path.get_xdata()) == 50
    assert np.allclose(np.hypot(path.get_xdata(), path.get_ydata()), synth.RADIUS)


def test_real_circle_path(synth):
    from varact.guidance.paths import Circle

    res = synth.make(path=Circle((0.0, 0.0), synth.RADIUS))
    ax = plot_trajectory(res, path_samples=64).axes[0]
    (path,) = [line for line in ax.lines if line.get_gid() == "path"]
    assert np.allclose(np.hypot(path.get_xdata(), path.get_ydata()), synth.RADIUS)


def test_draws_on_given_axes(result):
    import matplotlib.pyplot as plt

    fig, (left, right) = plt.subplots(1, 2)
    assert plot_trajectory(result, ax=right) is fig
    assert right.lines and not left.lines


@pytest.mark.parametrize("factory", [crab3, twin_propeller, supply_vessel])
def test_hull_encloses_every_thruster(factory):
    vehicle = factory()
    outline = MplPath(hull_outline(vehicle))
    points = [(t.x, t.y) for t in vehicle.thrusters]
    assert outline.contains_points(points).all()


def test_small_vehicle_on_a_large_path_is_magnified_and_says_so(result, synth):
    vehicle = result.vehicle
    assert body_scale_for(vehicle, 20.0) == 1.0
    scale = body_scale_for(vehicle, 1000.0)
    assert 16.0 <= scale * hull_size(vehicle) <= 40.0  # 1.6 % to 4 % of the extent
    assert scale == 20.0  # a round factor
    ax = plot_trajectory(result, body_scale=5.0).axes[0]
    hull = _patches(ax, "hull")[0]
    width = np.ptp(hull.get_xy()[:, 0]), np.ptp(hull.get_xy()[:, 1])
    assert max(width) > 5.0 * hull_size(vehicle)  # at least the half-length x2 x5 / 2
    res = synth.make()
    res.timeseries["x"] *= 100.0
    res.timeseries["y"] *= 100.0
    ax = plot_trajectory(res, path_samples=20).axes[0]
    assert any(text.get_text().startswith("vehicle drawn x") for text in ax.texts)


def test_no_poses_and_bad_poses(result):
    ax = plot_trajectory(result, poses=0).axes[0]
    assert not _patches(ax, "hull") and not _quivers(ax)
    with pytest.raises(ValidationError, match="poses"):
        plot_trajectory(result, poses=-1)
    with pytest.raises(ValidationError, match="results"):
        plot_trajectory([])
