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
    (["bench", "--output", "{missing}/table.md"], "--output"),
])
def test_unknown_names_are_refused_before_anything_runs(argv, named, capsys, tmp_path):
    argv = [part.format(missing=tmp_path / "missing") for part in argv]
    try:
        status = cli.main(argv)
    except SystemExit as stop:  # argparse refuses bad --allocators names while parsing
        status = stop.code
    assert status == 2
    captured = capsys.readouterr()
    assert named in captured.err and "Traceback" not in captured.err
    assert captured.out == ""  # nothing was timed


def test_help_is_plain_text_from_the_module_entry_point():
    done = subprocess.run([sys.executable, "-m", "varact.bench", "--help"], capture_output=True,
                          text=True, check=True)
    text = done.stdout
    assert "--full" in text and "bare DAQP" in text
    assert "``" not in text and ":mod:" not in text and ":class:" not in text
