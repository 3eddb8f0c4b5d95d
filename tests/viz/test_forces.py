import numpy as np
import pytest
from matplotlib.figure import Figure

from varact.errors import ValidationError
from varact.plant import crab3, supply_vessel
from varact.viz import plot_forces
from varact.viz._common import force_unit


def _gid(ax, gid):
    return [a for a in [*ax.lines, *ax.patches] if a.get_gid() == gid]


def _band(patch):
    if hasattr(patch, "get_height"):  # matplotlib >= 3.9: a Rectangle
        ys = [patch.get_y(), patch.get_y() + patch.get_height()]
    else:  # older: a Polygon
        ys = patch.get_xy()[:, 1]
    return float(np.min(ys)), float(np.max(ys))


def test_one_subplot_per_thruster_with_units(result):
    fig = plot_forces(result)
    assert isinstance(fig, Figure)
    assert len(fig.axes) == result.n_thrusters
    for ax, name in zip(fig.axes, result.vehicle.thruster_names, strict=True):
        assert ax.get_ylabel() == f"{name}\nforce [N]"
    assert fig.axes[-1].get_xlabel() == "time t [s]"


def test_commanded_and_produced_lines_are_the_columns(synth):
    res = synth.make(over_limit=True)
    fig = plot_forces(res)
    for i, ax in enumerate(fig.axes):
        (produced,) = _gid(ax, "produced")
        (commanded,) = _gid(ax, "commanded")
        assert np.allclose(produced.get_ydata(), res.timeseries[f"thrust_{i}"])
        assert np.allclose(commanded.get_ydata(), res.timeseries[f"command_{i}"])
        assert commanded.get_linestyle() == "--"
    assert not _gid(plot_forces(res, show_commands=False).axes[0], "commanded")


def test_limit_bands_outside_the_limits_and_hold_the_data(synth):
    res = synth.make(over_limit=True)
    fig = plot_forces(res)
    for i, ax in enumerate(fig.axes):
        bands = sorted(_band(p) for p in _gid(ax, "limit-band"))
        assert len(bands) == 2
        bottom, top = ax.get_ylim()
        assert bands[0] == pytest.approx((bottom, res.vehicle.lower[i]))
        assert bands[1] == pytest.approx((res.vehicle.upper[i], top))
        command = res.timeseries[f"command_{i}"]
        assert bottom < command.min() and command.max() < top
    # the over-limit command of thruster 0 reaches into the upper band
    assert res.timeseries["command_0"].max() > res.vehicle.upper[0]


def test_dead_zone_shaded_only_when_there_is_one(synth):
    res = synth.make()
    assert not _gid(plot_forces(res).axes[0], "dead-zone")
    res.vehicle = crab3(dead_zone=0.3)
    for ax in plot_forces(res).axes:
        (zone,) = _gid(ax, "dead-zone")
        assert _band(zone) == pytest.approx((-0.3, 0.3))
        assert any("dead zone" in t.get_text() for t in ax.texts)


def test_fault_marked_on_every_subplot(result, synth):
    fig = plot_forces(result)
    for ax in fig.axes:
        (line,) = _gid(ax, "event-fault")
        assert line.get_xdata()[0] == pytest.approx(synth.FAULT_TIME)
    assert any(t.get_text() == "fault T2" for t in fig.axes[0].texts)


def test_overlay_one_colour_per_result_and_legend(results):
    fig = plot_forces(results)
    for ax in fig.axes:
        produced = _gid(ax, "produced")
        assert len(produced) == 2
        assert produced[0].get_color() != produced[1].get_color()
    legend = [t.get_text() for t in fig.axes[0].get_legend().get_texts()]
    assert legend == ["produced", "commanded", "pinv-zeta", "qp"]
    assert "pinv-zeta" not in fig._suptitle.get_text()


def test_overlay_needs_the_same_thrusters(results, synth):
    from varact.plant import twin_propeller

    other = synth.make("wls")
    other.vehicle = twin_propeller()
    with pytest.raises(ValidationError, match="thrusters"):
        plot_forces([results[0], other])


def test_large_vehicles_in_kilonewtons():
    assert force_unit(crab3()) == (1.0, "N")
    assert force_unit(supply_vessel()) == (1e-3, "kN")
