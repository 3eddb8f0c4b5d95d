import math

import numpy as np
import pytest

from varact.errors import ValidationError
from varact.viz import plot_tracking


def _event_lines(ax, kind):
    return [line for line in ax.lines if line.get_gid() == f"event-{kind}"]


def test_three_stacked_axes_sharing_time_with_units(result):
    fig = plot_tracking(result)
    axes = fig.axes
    assert len(axes) == 3
    assert [ax.get_ylabel() for ax in axes] == [
        "cross-track error y1 [m]", "psi - delta [rad]", "speed nu [m/s]"]
    assert axes[-1].get_xlabel() == "time t [s]"
    assert axes[0].get_shared_x_axes().joined(axes[0], axes[2])


def test_curves_are_the_columns(result):
    axes = plot_tracking(result).axes
    frame = result.timeseries
    y1, psi_delta, nu = (ax.lines[0] for ax in axes)
    assert np.allclose(y1.get_xdata(), frame["t"])
    assert np.allclose(y1.get_ydata(), frame["y1"])
    assert np.allclose(psi_delta.get_ydata(), frame["psi"] - frame["delta"])
    assert np.allclose(nu.get_ydata(), frame["nu"])


def test_psi_minus_delta_is_wrapped(synth):
    res = synth.make()
    res.timeseries["psi"] = res.timeseries["delta"] + 2 * math.pi + 0.1
    line = plot_tracking(res).axes[1].lines[0]
    assert np.allclose(line.get_ydata(), 0.1)


def test_fault_and_law_switch_lines_on_every_axes_with_labels(results, synth):
    fig = plot_tracking(results)
    for ax in fig.axes:
        (fault,) = _event_lines(ax, "fault")  # both results' identical faults drawn once
        assert fault.get_xdata()[0] == pytest.approx(synth.FAULT_TIME)
        (switch,) = _event_lines(ax, "law-switch")
        assert switch.get_xdata()[0] == pytest.approx(30.0)
    texts = [t.get_text() for t in fig.axes[0].texts]
    assert "fault T2" in texts
    assert "law C'" in texts


def test_overlay_legend_names_allocators(results):
    ax = plot_tracking(results).axes[0]
    assert [t.get_text() for t in ax.get_legend().get_texts()] == ["pinv-zeta", "qp"]
    colours = {line.get_color() for line in ax.lines if line.get_gid() is None
               and len(line.get_xdata()) > 2}
    assert len(colours) == 2


def test_duplicate_allocators_get_unique_labels(synth):
    runs = [synth.make("qp", label="a"), synth.make("qp", label="b")]
    ax = plot_tracking(runs).axes[0]
    assert [t.get_text() for t in ax.get_legend().get_texts()] == ["qp (a)", "qp (b)"]


def test_given_axes_and_wrong_number(result):
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(3, 1)
    assert plot_tracking(result, axes=axes) is fig
    with pytest.raises(ValidationError, match="three axes"):
        plot_tracking(result, axes=axes[:2])


def test_missing_column_is_a_clear_error(synth):
    res = synth.make()
    res.timeseries = res.timeseries.drop(columns=["y1"])
    with pytest.raises(ValidationError, match="y1"):
        plot_tracking(res)
