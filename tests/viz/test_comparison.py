import numpy as np
import pytest

from varact.errors import ValidationError
from varact.viz import plot_comparison


def _runs(synth):
    runs = [synth.make("pinv-zeta", over_limit=True, seed=1), synth.make("qp", seed=2),
            synth.make("hqp", seed=3)]
    runs[2].timeseries["y1"] *= 10.0
    return runs


def test_layout_shared_time_and_titles(synth):
    runs = _runs(synth)
    fig = plot_comparison(runs)
    n, m = runs[0].n_thrusters, len(runs)
    assert len(fig.axes) == 3 + n * m
    top, heading, yaw = fig.axes[:3]
    forces = fig.axes[3:]
    for ax in fig.axes[1:]:
        assert top.get_shared_x_axes().joined(top, ax)
    assert "|y1| [m]" in top.get_ylabel() and top.get_yscale() == "log"
    assert "heading" in heading.get_ylabel() and "[rad]" in heading.get_ylabel()
    assert "yaw rate" in yaw.get_ylabel() and "[rad/s]" in yaw.get_ylabel()
    assert [ax.get_title() for ax in forces[:m]] == ["pinv-zeta", "qp", "hqp"]
    assert [forces[k * m].get_ylabel() for k in range(n)] == ["T1 [N]", "T2 [N]", "T3 [N]"]


def test_zoomed_after_the_fault_and_fault_marked_everywhere(synth):
    runs = _runs(synth)
    fig = plot_comparison(runs, before=4.0)
    top = fig.axes[0]
    assert top.get_xlim() == pytest.approx((synth.FAULT_TIME - 4.0, runs[0].timeseries["t"].max()))
    for ax in fig.axes:
        (line,) = [line for line in ax.lines if line.get_gid() == "event-fault"]
        assert line.get_xdata()[0] == pytest.approx(synth.FAULT_TIME)
    assert [t.get_text() for t in top.texts if (t.get_gid() or "").startswith("event")] == [
        "fault T2"]
    # the cross-track axis holds the largest |y1| after the zoom start, not the approach
    frame = runs[2].timeseries
    later = np.abs(frame["y1"][frame["t"] >= synth.FAULT_TIME - 4.0]).max()
    assert top.get_ylim()[1] >= later
    assert top.get_ylim()[1] < np.abs(frame["y1"]).max()


def test_curves_are_the_columns(synth):
    runs = _runs(synth)
    fig = plot_comparison(runs, fault_time=0.0, before=0.0)
    top, heading, yaw = fig.axes[:3]
    for k, run in enumerate(runs):
        frame = run.timeseries
        y1 = [line for line in top.lines if line.get_gid() == "y1"][k]
        assert np.allclose(y1.get_ydata(), np.maximum(np.abs(frame["y1"]), 1e-4))
        theta = [line for line in heading.lines if line.get_gid() == "heading"][k]
        assert np.allclose(theta.get_ydata(), frame["theta_m"])
        rate = [line for line in yaw.lines if line.get_gid() == "yaw-rate"][k]
        assert np.allclose(rate.get_ydata(), frame["r"])


def test_forces_against_their_limits_with_off_scale_noted(synth):
    runs = _runs(synth)
    runs[0].timeseries["command_0"] *= 3.0  # up to 9 N against limits of +-2 N
    fig = plot_comparison(runs)
    m = len(runs)
    vehicle = runs[0].vehicle
    for i in range(vehicle.n_thrusters):
        row = fig.axes[3 + i * m: 3 + (i + 1) * m]
        span = vehicle.upper[i] - vehicle.lower[i]
        for ax in row:
            limits = sorted(line.get_ydata()[0] for line in ax.lines if line.get_gid() == "limit")
            assert limits == pytest.approx([vehicle.lower[i], vehicle.upper[i]])
            assert ax.get_ylim() == pytest.approx((vehicle.lower[i] - 0.5 * span,
                                                   vehicle.upper[i] + 0.5 * span))
    # pinv-zeta's T1 commands far beyond the drawn scale: noted on its panel only
    notes = [[t for t in ax.texts if t.get_gid() == "off-scale-note"] for ax in fig.axes[3:]]
    assert notes[0] and not any(notes[1:m])


def test_identical_runs_are_noted(synth):
    runs = [synth.make("pinv-zeta"), synth.make("pinv-clip")]
    fig = plot_comparison(runs)
    for ax in fig.axes[:3]:
        assert any("pinv-zeta and pinv-clip coincide" in t.get_text() for t in ax.texts)
        curves = [line for line in ax.lines if line.get_gid() in ("y1", "heading", "yaw-rate")]
        assert curves[0].get_linestyle() != curves[1].get_linestyle()


def test_bad_arguments(synth):
    from varact.plant import twin_propeller

    other = synth.make()
    other.vehicle = twin_propeller()
    with pytest.raises(ValidationError, match="thrusters"):
        plot_comparison([synth.make(), other])
    with pytest.raises(ValidationError, match="before"):
        plot_comparison([synth.make()], before=-1.0)
