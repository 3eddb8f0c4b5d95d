"""Figures that show their data: overlaps told apart, labels that do not collide, honest labels.

Checked through the returned matplotlib objects: artists, styles, texts and the rendered
bounding boxes of the texts.
"""

import math
from itertools import combinations

import numpy as np
import pytest

from varact.sim.result import SimEvent
from varact.viz import (
    plot_efficiencies,
    plot_forces,
    plot_tracking,
    plot_trajectory,
)
from varact.viz._common import event_label


def _rendered(fig):
    fig.canvas.draw()
    return fig.canvas.get_renderer()


def _boxes(fig, texts):
    renderer = _rendered(fig)
    return [text.get_window_extent(renderer) for text in texts]


def _event_texts(fig):
    return [t for ax in fig.axes for t in ax.texts
            if (t.get_gid() or "").startswith("event-label")]


def _overlap(a, b):
    return a.x0 < b.x1 and b.x0 < a.x1 and a.y0 < b.y1 and b.y0 < a.y1


def _twins(synth):
    """Two allocators whose runs are identical (a real case: pinv-clip and pinv-zeta)."""
    return [synth.make("pinv-zeta"), synth.make("pinv-clip")]


# --- overlapping runs -------------------------------------------------------------------

def test_identical_tracks_differ_in_style_and_are_noted(synth):
    ax = plot_trajectory(_twins(synth), poses=0).axes[0]
    tracks = [line for line in ax.lines if line.get_gid() == "track"]
    assert len(tracks) == 2
    assert tracks[0].get_linestyle() != tracks[1].get_linestyle()
    assert tracks[0].get_marker() != tracks[1].get_marker()
    notes = " ".join(t.get_text() for t in ax.texts)
    assert "pinv-zeta and pinv-clip coincide" in notes
    # the coinciding run's vehicle is drawn once, not twice on top of itself
    ax = plot_trajectory(_twins(synth), poses=3).axes[0]
    assert len([p for p in ax.patches if p.get_gid() == "hull"]) == 3


def test_different_tracks_are_not_called_coincident(synth):
    runs = _twins(synth)
    runs[1].timeseries["x"] += 1.0
    ax = plot_trajectory(runs, poses=0).axes[0]
    assert "coincide" not in " ".join(t.get_text() for t in ax.texts)


def test_identical_tracking_curves_differ_in_style_and_are_noted(synth):
    fig = plot_tracking(_twins(synth))
    for ax in fig.axes:
        curves = [line for line in ax.lines if len(line.get_xdata()) > 2]
        assert len({line.get_linestyle() for line in curves}) == 2
        assert any("coincide" in t.get_text() for t in ax.texts)


def test_identical_forces_overlay_is_noted(synth):
    fig = plot_forces(_twins(synth))
    produced = [line for line in fig.axes[0].lines if line.get_gid() == "produced"]
    assert len({line.get_linestyle() for line in produced}) == 2
    assert all(any("coincide" in t.get_text() for t in ax.texts) for ax in fig.axes)


# --- labels that do not collide or get clipped --------------------------------------------

def test_simultaneous_fault_and_law_switch_labels_do_not_overlap(synth):
    run = synth.make(law_switch=synth.FAULT_TIME)
    for fig in (plot_tracking(run), plot_efficiencies(run), plot_forces(run)):
        texts = _event_texts(fig)
        assert {t.get_text() for t in texts} >= {"fault T2", "law C'"}
        for a, b in combinations(_boxes(fig, texts), 2):
            assert not _overlap(a, b)


def test_event_labels_stay_clear_of_the_title(synth):
    run = synth.make(law_switch=synth.FAULT_TIME)
    fig = plot_efficiencies(run)
    ax = fig.axes[0]
    (title_box,) = _boxes(fig, [ax.title])
    for box in _boxes(fig, _event_texts(fig)):
        assert not _overlap(box, title_box)
    fig = plot_tracking(run)
    suptitle = fig.get_suptitle()
    assert suptitle
    (title_box,) = _boxes(fig, [fig._suptitle])
    for box in _boxes(fig, _event_texts(fig)):
        assert not _overlap(box, title_box)


def test_a_label_at_the_right_edge_stays_inside_the_axes(synth):
    run = synth.make()
    end = float(run.timeseries["t"].iloc[-1])
    run.events = [SimEvent(end, "fault", "T2: d 1 -> 0", {"thruster": 1})]
    fig = plot_tracking(run)
    ax = fig.axes[0]
    (box,) = _boxes(fig, _event_texts(fig))
    axes_box = ax.get_window_extent(fig.canvas.get_renderer())
    assert axes_box.x0 - 1 <= box.x0 and box.x1 <= axes_box.x1 + 1


def test_trajectory_fault_text_at_the_right_edge_is_not_clipped(synth):
    run = synth.make(duration=70.0)
    # the synthetic vehicle is at the right-most point of its circle at t = 2 pi R / 1 m/s
    rightmost = 2 * math.pi * synth.RADIUS
    run.events = [SimEvent(rightmost, "fault", "T2: d 1 -> 0", {"thruster": 1})]
    fig = plot_trajectory(run, poses=0)
    ax = fig.axes[0]
    (text,) = [t for t in ax.texts if t.get_gid() == "event-text"]
    assert text.get_text().startswith("fault T2")
    (box,) = _boxes(fig, [text])
    axes_box = ax.get_window_extent(fig.canvas.get_renderer())
    assert axes_box.x0 <= box.x0 and box.x1 <= axes_box.x1


# --- honest labels --------------------------------------------------------------------------

def test_efficiency_title_does_not_name_an_allocator(synth):
    run = synth.make("hqp", label="crab3 circle")
    title = plot_efficiencies(run).axes[0].get_title()
    assert "hqp" not in title and "crab3 circle" in title


def test_a_returning_thruster_is_a_recovery_not_a_fault(synth):
    run = synth.make()
    t = run.timeseries["t"].to_numpy()
    # thruster T2 is off at the start, back at 10 s, lost again at 20 s
    run.timeseries["efficiency_1"] = np.where((t >= 10.0) & (t < synth.FAULT_TIME), 1.0, 0.0)
    run.events = [SimEvent(10.0, "fault", "T2: d 0 -> 1", {"thruster": 1, "value": 1.0}),
                  SimEvent(synth.FAULT_TIME, "fault", "T2: d 1 -> 0",
                           {"thruster": 1, "value": 0.0})]
    labels = [t.get_text() for t in _event_texts(plot_tracking(run))]
    assert labels == ["recovery T2", "fault T2"]


def test_cannot_follow_is_not_labelled_none(synth):
    event = SimEvent(5.0, "cannot-follow", "rank 1", {"from": "C", "to": "none"})
    run = synth.make()
    run.events = [event]
    label = event_label(event, run.vehicle, run)
    assert label == "cannot follow"
    assert [t.get_text() for t in _event_texts(plot_tracking(run))] == ["cannot follow"]


def test_thrusters_named_t1_to_tn_when_unnamed_and_by_name_otherwise():
    from varact.plant import Thruster, Vehicle, twin_propeller
    from varact.plant.dynamics import RigidBody

    unnamed = Vehicle([Thruster(0.0, 0.5, 0.0, -1.0, 1.0), Thruster(0.0, -0.5, 0.0, -1.0, 1.0),
                       Thruster(0.5, 0.0, math.pi / 2, -1.0, 1.0)], RigidBody(1.0, 1.0))
    assert unnamed.thruster_names == ["T1", "T2", "T3"]
    event = SimEvent(1.0, "fault", "", {"thruster": 0})
    assert event_label(event, unnamed) == "fault T1"
    assert event_label(event, twin_propeller()) == "fault starboard"


def test_fault_event_text_uses_the_thruster_name():
    from varact.guidance import Circle, FixedHeading, PathFollower
    from varact.plant import StepEfficiency, crab3
    from varact.sim import simulate

    vehicle = crab3().with_efficiency({0: StepEfficiency(time=0.2, value=0.0)})
    follower = PathFollower(Circle((0, 0), 10.0), vehicle.dynamics,
                            orientation=FixedHeading(0.0))
    result = simulate(vehicle, None, follower, "qp", initial_state=[10, 0, 0, 0, 1, 0],
                      duration=0.5)
    (fault,) = [e for e in result.events if e.kind == "fault"]
    assert fault.description.startswith("T1: ")


# --- long paths -------------------------------------------------------------------------------

def test_long_path_is_zoomed_on_the_travelled_part_with_an_inset(synth):
    run = synth.make(path=synth.StubCircle(1000.0))
    run.timeseries["x"] += 990.0  # the synthetic track runs near (1000, 0) on the big circle
    fig = plot_trajectory(run, poses=2)
    ax = fig.axes[0]
    x = run.timeseries["x"].to_numpy()
    y = run.timeseries["y"].to_numpy()
    x0, x1 = ax.get_xlim()
    y0, y1 = ax.get_ylim()
    assert x0 <= x.min() and x.max() <= x1 and y0 <= y.min() and y.max() <= y1
    # the track fills the view instead of being a dot on a 2 km circle
    assert max(x1 - x0, y1 - y0) < 3 * max(np.ptp(x), np.ptp(y))
    insets = [child for child in ax.child_axes if child.get_gid() == "whole-path-inset"]
    assert len(insets) == 1
    assert any("zoomed" in t.get_text() for t in ax.texts)
    (area,) = [p for p in insets[0].patches if p.get_gid() == "zoom-area"]
    assert area.get_x() <= x.min() and area.get_x() + area.get_width() >= x.max()


def test_a_path_travelled_whole_is_not_zoomed(result):
    ax = plot_trajectory(result, poses=0).axes[0]
    assert not ax.child_axes
    assert not any("zoomed" in t.get_text() for t in ax.texts)


@pytest.mark.parametrize("zoom", [True, False])
def test_zoom_can_be_forced(synth, zoom):
    run = synth.make(path=synth.StubCircle(1000.0))
    ax = plot_trajectory(run, poses=0, zoom=zoom, inset=False).axes[0]
    width = np.diff(ax.get_xlim())[0]
    assert (width < 500.0) == zoom
