"""`varact bench` on the command line: clean errors first, plain help."""

from __future__ import annotations

import subprocess
import sys

import pytest

from varact import cli


@pytest.mark.parametrize("argv, named", [
    (["bench", "--allocators", "qp,pinv-zetta"], "pinv-zetta"),
    (["bench", "--allocators", "nope"], "nope"),
    (["bench", "--solvers", "daqpp"], "daqpp"),
    (["bench", "--allocators", ""], "--allocators"),
    (["bench", "--steps", "0"], "--steps"),
    (["bench", "--output", "/no/such/folder/table.md"], "--output"),
])
def test_unknown_names_are_refused_before_anything_runs(argv, named, capsys):
    assert cli.main(argv) == 2
    captured = capsys.readouterr()
    assert named in captured.err and "Traceback" not in captured.err
    assert captured.out == ""  # nothing was timed


def test_help_is_plain_text_from_the_module_entry_point():
    done = subprocess.run([sys.executable, "-m", "varact.bench", "--help"], capture_output=True,
                          text=True, check=True)
    text = done.stdout
    assert "--full" in text and "bare DAQP" in text
    assert "``" not in text and ":mod:" not in text and ":class:" not in text
