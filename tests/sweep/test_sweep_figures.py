"""Sweep figures draw the store's numbers: group means, percentile bands, heat-map cells."""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
import pytest

from varact.errors import ValidationError
from varact.viz.sweep import plot_sweep_lines, plot_sweep_map, save_sweep_figures

PNG = b"\x89PNG\r\n\x1a\n"


def _frame() -> pd.DataFrame:
    rng = np.random.default_rng(0)
    rows = []
    for allocator, offset in (("qp", 0.0), ("wls", 10.0)):
        for t in (1.0, 2.0, 3.0):
            for value in (0.0, 0.5):
                for repeat in range(3):
                    rows.append({"allocator": allocator, "status": "ok", "t": t, "v": value,
                                 "metric": offset + t * 2 + value + rng.normal(0, 0.1),
                                 "repeat": repeat})
    rows.append({"allocator": "qp", "status": "failed", "t": 1.0, "v": 0.0, "metric": np.nan,
                 "repeat": 0})
    return pd.DataFrame(rows)


def test_lines_are_the_group_means_and_the_band_their_percentiles():
    frame = _frame()
    fig = plot_sweep_lines(frame, "metric", "t")
    ax = fig.axes[0]
    ok = frame[frame["status"] == "ok"]
    for line, allocator in zip(ax.lines, ("qp", "wls"), strict=True):
        means = ok[ok["allocator"] == allocator].groupby("t")["metric"].mean()
        assert np.allclose(line.get_xdata(), means.index)
        assert np.allclose(line.get_ydata(), means.to_numpy())
        assert f"{allocator} (18 runs)" == line.get_label()
    band = ax.collections[0].get_paths()[0].vertices[:, 1]
    qp = ok[ok["allocator"] == "qp"].groupby("t")["metric"]
    assert np.isclose(band.min(), qp.quantile(0.1).min())
    assert np.isclose(band.max(), qp.quantile(0.9).max())
    plt.close(fig)


def test_the_heat_map_cells_are_the_means_of_their_runs():
    frame = _frame()
    fig = plot_sweep_map(frame, "metric", "t", "v")
    ok = frame[frame["status"] == "ok"]
    for ax, allocator in zip(fig.axes[:2], ("qp", "wls"), strict=True):
        image = ax.get_images()[0].get_array()
        expected = ok[ok["allocator"] == allocator].pivot_table(
            index="v", columns="t", values="metric", aggfunc="mean")
        assert np.allclose(image, expected.to_numpy())
        assert ax.get_title() == allocator
    plt.close(fig)


def test_a_continuous_parameter_is_binned():
    rng = np.random.default_rng(1)
    frame = pd.DataFrame({"allocator": "qp", "status": "ok", "s": rng.uniform(0, 1, 400)})
    frame["metric"] = 3 * frame["s"]
    line = plot_sweep_lines(frame, "metric", "s").axes[0].lines[0]
    x = line.get_xdata()
    assert len(x) == 10 and np.allclose(np.diff(x), np.diff(x)[0])
    # the mean of a linear metric in a bin is its value at the bin centre (within noise)
    assert np.allclose(line.get_ydata(), 3 * x, atol=0.05)
    plt.close("all")


def test_save_writes_lines_and_maps_and_bad_columns_are_named(tmp_path):
    frame = _frame()
    written = save_sweep_figures(frame, tmp_path, ["t", "v"], ["metric", "status"])
    assert [p.name for p in written] == ["sweep-metric.png", "sweep-metric-map.png"]
    assert all(p.read_bytes().startswith(PNG) for p in written)
    assert save_sweep_figures(frame, tmp_path / "none", ["allocator"], ["metric"]) == []
    with pytest.raises(ValidationError, match="^metric"):
        plot_sweep_lines(frame, "status", "t")
    with pytest.raises(ValidationError, match="^parameter"):
        plot_sweep_map(frame, "metric", "t", "allocator")
