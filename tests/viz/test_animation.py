import importlib.util
import os

import pytest
from PIL import Image

from varact.errors import ValidationError
from varact.viz import MissingDependencyError, animate


def test_gif_written_atomically_with_the_frames(result, tmp_path):
    target = tmp_path / "run.gif"
    assert animate(result, target, fps=10, max_frames=4) == target
    with Image.open(target) as image:
        assert image.format == "GIF"
        assert image.n_frames == 4
        assert image.size[0] > 100
    assert os.listdir(tmp_path) == ["run.gif"]


def test_fewer_rows_than_frames(synth, tmp_path):
    res = synth.make(duration=0.3)  # 3 rows
    animate(res, tmp_path / "short.gif", max_frames=50)
    with Image.open(tmp_path / "short.gif") as image:
        assert image.n_frames == 3


def test_missing_pillow_is_a_clear_error(result, tmp_path, monkeypatch):
    real = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec",
                        lambda name, *args: None if name == "PIL" else real(name, *args))
    with pytest.raises(MissingDependencyError, match="pillow") as caught:
        animate(result, tmp_path / "run.gif", max_frames=2)
    assert isinstance(caught.value, ImportError)
    assert os.listdir(tmp_path) == []


def test_failure_while_writing_leaves_nothing(result, tmp_path, monkeypatch):
    import matplotlib.animation

    grab = matplotlib.animation.PillowWriter.grab_frame
    calls = []

    def broken(self, *args, **kwargs):
        # the first frame is written (matplotlib then still finishes a one-frame GIF into
        # the temporary file), the second fails
        calls.append(1)
        if len(calls) > 1:
            raise RuntimeError("disk full")
        return grab(self, *args, **kwargs)

    monkeypatch.setattr(matplotlib.animation.PillowWriter, "grab_frame", broken)
    with pytest.raises(RuntimeError, match="disk full"):
        animate(result, tmp_path / "run.gif", max_frames=3)
    assert len(calls) == 2
    assert os.listdir(tmp_path) == []


@pytest.mark.parametrize("kwargs, match", [
    ({"path_to_gif": "run.png"}, "gif"),
    ({"fps": 0}, "fps"),
    ({"max_frames": 0}, "max_frames"),
])
def test_bad_arguments(result, tmp_path, kwargs, match):
    arguments = {"path_to_gif": tmp_path / "run.gif", **kwargs}
    if not os.path.isabs(str(arguments["path_to_gif"])):
        arguments["path_to_gif"] = tmp_path / arguments["path_to_gif"]
    with pytest.raises(ValidationError, match=match):
        animate(result, **arguments)
    assert os.listdir(tmp_path) == []
