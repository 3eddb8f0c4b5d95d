import numpy as np
import pytest

from varact.viz import plot_allocation_times


def _gid(ax, gid):
    return [line for line in ax.lines if line.get_gid() == gid]


def test_histogram_per_allocator_in_microseconds(results):
    ax = plot_allocation_times(results).axes[0]
    assert ax.get_xlabel().startswith("allocation time [µs]")
    assert "[-]" in ax.get_ylabel()
    histograms = [p for p in ax.patches if p.get_gid() == "histogram"]
    assert len(histograms) == 2
    for k, res in enumerate(results):
        times = res.timeseries["alloc_time"].to_numpy() * 1e6
        (median,) = [_gid(ax, "median")[k]]
        (p99,) = [_gid(ax, "p99")[k]]
        assert median.get_xdata()[0] == pytest.approx(np.median(times))
        assert p99.get_xdata()[0] == pytest.approx(np.percentile(times, 99))
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    assert all("e+" not in label for label in labels)


def test_one_legend_entry_per_allocator_with_its_median_and_p99(results):
    ax = plot_allocation_times(results).axes[0]
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    assert len(labels) == len(results)
    for label, res in zip(labels, results, strict=True):
        times = res.timeseries["alloc_time"].to_numpy() * 1e6
        assert label.startswith(f"{res.allocator}: median ")
        median = float(label.split("median ")[1].split(" µs")[0])
        p99 = float(label.split("p99 ")[1].split(" µs")[0])
        assert median == pytest.approx(np.median(times), rel=0.01)
        assert p99 == pytest.approx(np.percentile(times, 99), rel=0.01)


def test_histograms_are_unfilled_steps_told_apart_by_line_style(results):
    ax = plot_allocation_times(results).axes[0]
    histograms = [p for p in ax.patches if p.get_gid() == "histogram"]
    assert not any(p.get_fill() for p in histograms)  # no translucent overlap hiding data
    assert len({p.get_linestyle() for p in histograms}) == len(results)
    assert len({p.get_edgecolor() for p in histograms}) == len(results)


def test_log_axis_when_times_span_decades(synth, results):
    wide = [synth.make("a", alloc_scale=10e-6), synth.make("b", alloc_scale=5e-3)]
    ax = plot_allocation_times(wide).axes[0]
    assert ax.get_xscale() == "log"
    assert "log scale" in ax.get_xlabel()
    ax = plot_allocation_times(results[0]).axes[0]
    assert ax.get_xscale() == "linear" and "log" not in ax.get_xlabel()


def test_no_timing_column_gives_a_note_not_an_error(synth):
    res = synth.make()
    res.timeseries = res.timeseries.drop(columns=["alloc_time"])
    ax = plot_allocation_times(res).axes[0]
    assert any("no allocation time" in t.get_text() for t in ax.texts)
