import numpy as np
import pytest

from varact.viz import plot_efficiencies


def _gid(ax, gid):
    return [line for line in ax.lines if line.get_gid() == gid]


def test_one_curve_per_thruster_with_units(result, synth):
    ax = plot_efficiencies(result).axes[0]
    curves = _gid(ax, "efficiency")
    assert len(curves) == result.n_thrusters
    assert ax.get_ylabel() == "efficiency d [-]"
    assert ax.get_xlabel() == "time t [s]"
    for i, line in enumerate(curves):
        # within the small display offset of the true values
        assert np.allclose(line.get_ydata(), result.timeseries[f"efficiency_{i}"], atol=0.01)
    lost = curves[synth.LOST].get_ydata()
    t = np.asarray(curves[synth.LOST].get_xdata())
    assert lost[t >= synth.FAULT_TIME].max() < 0.01
    assert lost[t < synth.FAULT_TIME].min() > 0.99


def test_estimate_dashed_only_where_it_differs(result, synth):
    assert not _gid(plot_efficiencies(result).axes[0], "estimate")
    res = synth.make(estimate_lag=2.0)
    ax = plot_efficiencies(res).axes[0]
    (estimate,) = _gid(ax, "estimate")
    assert estimate.get_linestyle() == "--"
    assert estimate.get_color() == _gid(ax, "efficiency")[synth.LOST].get_color()
    assert any("T2 estimate" == t.get_text() for t in ax.get_legend().get_texts())


def test_fault_line(result, synth):
    ax = plot_efficiencies(result).axes[0]
    (line,) = _gid(ax, "event-fault")
    assert line.get_xdata()[0] == pytest.approx(synth.FAULT_TIME)
