"""The degradation curve (varact.sim.degradation), its figure and ``varact degrade``."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")

import numpy as np
import pandas as pd
import pytest

from varact.cli import main
from varact.errors import ValidationError
from varact.sim.degradation import (
    CASES,
    best_fraction,
    degradation_curve,
    efficiency_pattern,
)
from varact.viz.degradation import plot_degradation


def test_best_fraction_analytic():
    # one force in [-1, 1] asked for 2: best is 1, half of it
    assert best_fraction([[1.0]], [2.0], [-1.0], [1.0]) == pytest.approx(0.5, abs=1e-12)
    # two orthogonal forces, one saturating: residual (0, 1) of (3, 4) -> 1 - 1/5
    G = np.eye(2)
    assert best_fraction(G, [3.0, 4.0], [-5.0, -3.0], [5.0, 3.0]) == pytest.approx(0.8)
    assert best_fraction(G, [3.0, 4.0], [-5.0, -5.0], [5.0, 5.0]) == pytest.approx(1.0)


def test_crab3_curve_optimal_allocators_reach_the_bounded_optimum():
    levels = np.linspace(1.0, 0.0, 11)
    frame = degradation_curve("crab3", ("qp", "hqp", "wls", "pinv-clip"), levels,
                              orientation=False)
    assert len(frame) == 4 * levels.size
    # nobody beats the bounded least-squares optimum (it is the best within the bounds)
    assert (frame.attained <= frame.attainable + 1e-7).all()
    for name in ("qp", "hqp", "wls"):
        rows = frame[frame.allocator == name]
        np.testing.assert_allclose(rows.attained, rows.attainable, atol=1e-6)
    # nominal: delivered; lost everything: nothing
    top = frame[frame.d == 1.0]
    assert np.allclose(top.attained, 1.0, atol=1e-6) and np.allclose(top.attainable, 1.0)
    assert np.allclose(frame[frame.d == 0.0].attained, 0.0, atol=1e-9)
    # the attainable fraction falls monotonically with d (the bounds shrink with it)
    reference = frame.groupby("d").attainable.first().sort_index().to_numpy()
    assert np.all(np.diff(reference) >= -1e-9)


def test_efficiency_pattern():
    np.testing.assert_array_equal(efficiency_pattern(3, 0.4), [0.4, 0.4, 0.4])
    np.testing.assert_array_equal(efficiency_pattern(3, 0.4, 1), [1.0, 0.4, 1.0])
    with pytest.raises(ValidationError, match="pattern"):
        efficiency_pattern(3, 0.4, 3)
    with pytest.raises(ValidationError, match="case"):
        degradation_curve("nope")
    assert set(CASES) == {"crab3", "twin-propeller", "seed-auv", "supply-vessel"}


def test_plot_one_line_per_allocator_and_the_reference():
    frame = degradation_curve("twin-propeller", ("qp", "hqp"), [1.0, 0.5, 0.0])
    fig = plot_degradation({"twin-propeller": frame, "again": frame})
    first = fig.axes[0]
    labels = [line.get_label() for line in first.get_lines()]
    assert labels == ["attainable (bounds)", "qp", "hqp"]
    np.testing.assert_allclose(first.get_lines()[1].get_xdata(), [0.0, 0.5, 1.0])
    assert first.get_xlabel().startswith("efficiency d")


def test_cli_degrade_writes_the_table_figure_and_csv(tmp_path, capsys):
    figure, table = tmp_path / "curve.png", tmp_path / "curve.csv"
    status = main(["degrade", "--cases", "crab3", "--allocators", "qp,hqp", "--steps", "3",
                   "--figure", str(figure), "--csv", str(table)])
    assert status == 0
    out = capsys.readouterr().out
    assert "crab3: attained / demanded path acceleration" in out
    assert figure.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    frame = pd.read_csv(table)
    assert set(frame.allocator) == {"qp", "hqp"} and set(frame.d) == {0.0, 0.5, 1.0}
    assert frame[frame.d == 1.0].attained.min() == pytest.approx(1.0, abs=1e-6)


@pytest.mark.parametrize("argv", [["--cases", "nope"], ["--allocators", "nope"],
                                  ["--thruster", "7", "--cases", "crab3"], ["--steps", "1"]])
def test_cli_degrade_bad_input(argv, capsys):
    assert main(["degrade", *argv]) != 0
    assert "varact" in capsys.readouterr().err
