import os

import matplotlib.pyplot as plt
import numpy as np
import pytest
from matplotlib.artist import Artist
from matplotlib.image import imread

import varact.viz.save as save_module
from varact.errors import ValidationError
from varact.viz import plot_tracking, save_figure, save_figures

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


def _assert_real_png(path):
    assert path.exists()
    assert path.read_bytes()[:8] == PNG_SIGNATURE
    assert path.stat().st_size > 5_000
    pixels = imread(path)
    assert pixels.ndim == 3 and pixels.shape[0] > 100 and pixels.shape[1] > 100
    assert float(np.var(pixels[..., :3])) > 1e-3  # not a blank image


class Boom(Artist):
    """An artist whose drawing fails (simulates an error in the middle of savefig)."""

    def draw(self, renderer):
        raise RuntimeError("boom")


def test_standard_set_for_one_result(result, tmp_path):
    written = save_figures(result, tmp_path / "out")
    names = [p.name for p in written]
    assert names == ["trajectory.png", "tracking.png", "forces.png", "efficiencies.png",
                     "allocation_times.png"]
    for path in written:
        _assert_real_png(path)
    assert sorted(os.listdir(tmp_path / "out")) == sorted(names)  # no temporary left
    assert plt.get_fignums() == []  # every figure closed


def test_several_results_each_overlay_both(results, tmp_path):
    each = save_figures(results, tmp_path, prefix="cmp-", dpi=60)
    assert [p.name for p in each] == [
        "cmp-trajectory.png", "cmp-tracking.png", "cmp-forces_pinv-zeta.png",
        "cmp-forces_qp.png", "cmp-efficiencies.png", "cmp-allocation_times.png"]
    overlay = save_figures(results, tmp_path / "o", forces="overlay", dpi=60)
    assert "forces_overlay.png" in [p.name for p in overlay]
    assert not any(p.name.startswith("forces_q") for p in overlay)
    both = save_figures(results, tmp_path / "b", forces="both", dpi=60)
    assert {"forces_qp.png", "forces_overlay.png"} <= {p.name for p in both}
    for path in both:
        _assert_real_png(path)
    assert plt.get_fignums() == []


def test_efficiencies_per_result_when_they_differ(results, tmp_path):
    results[1].timeseries["efficiency_2"] = 0.5
    names = [p.name for p in save_figures(results, tmp_path, dpi=50)]
    assert "efficiencies_pinv-zeta.png" in names and "efficiencies_qp.png" in names


def test_bad_arguments(result, tmp_path):
    with pytest.raises(ValidationError, match="forces"):
        save_figures(result, tmp_path, forces="sideways")
    with pytest.raises(ValidationError, match="prefix"):
        save_figures(result, tmp_path, prefix="a/b")
    assert os.listdir(tmp_path) == []


def test_overlay_of_different_vehicles_refused_before_writing(results, synth, tmp_path):
    from varact.plant import twin_propeller

    other = synth.make("wls")
    other.vehicle = twin_propeller()
    with pytest.raises(ValidationError, match="each"):
        save_figures([results[0], other], tmp_path / "out", forces="overlay")
    assert not (tmp_path / "out").exists()


def test_failing_savefig_leaves_no_partial_and_no_temporary_file(result, tmp_path):
    fig = plot_tracking(result)
    fig.add_artist(Boom())
    with pytest.raises(RuntimeError, match="boom"):
        save_figure(fig, tmp_path / "tracking.png")
    assert os.listdir(tmp_path) == []
    assert plt.get_fignums() == []  # closed also on failure


def test_failing_savefig_keeps_the_previous_file(result, tmp_path):
    target = tmp_path / "tracking.png"
    target.write_bytes(b"previous")
    fig = plot_tracking(result)
    fig.add_artist(Boom())
    with pytest.raises(RuntimeError):
        save_figure(fig, target)
    assert target.read_bytes() == b"previous"
    assert os.listdir(tmp_path) == ["tracking.png"]


def test_failure_in_the_middle_of_the_set(result, tmp_path, monkeypatch):
    def broken(results):
        fig = plt.figure()
        fig.add_artist(Boom())
        return fig

    monkeypatch.setattr(save_module, "plot_efficiencies", broken)
    with pytest.raises(RuntimeError, match="boom"):
        save_figures(result, tmp_path)
    assert sorted(os.listdir(tmp_path)) == ["forces.png", "tracking.png", "trajectory.png"]
    assert plt.get_fignums() == []


def test_written_file_is_readable_by_others(result, tmp_path):
    (path,) = [save_figure(plot_tracking(result), tmp_path / "t.png")]
    assert path.stat().st_mode & 0o044 == 0o044
