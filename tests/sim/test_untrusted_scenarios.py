"""Scenario files are untrusted input: every loader failure is a clean, fast error naming the file.

Each case is run through the command line (``varact run FILE --out DIR``): exit status 2, the
file named on stderr, no traceback, nothing written, and within a time bound (an unbounded
expression such as ``9**9**9`` used to hang the loader for more than 600 s).
"""

from __future__ import annotations

import subprocess
import sys

import pytest

PARAMETRIC = """
[scenario]
name = "hostile"
duration = 1.0
[vehicle]
preset = "crab3"
[path]
type = "parametric"
x = {x}
y = "t"
t_range = [0.0, 1.0]
"""


def _parametric(x_expression: str) -> str:
    return PARAMETRIC.format(x=f'"{x_expression}"')


DEEP_TOML = PARAMETRIC.format(x="1\nnested = " + "[" * 5000 + "]" * 5000)

CASES = [
    ("tower-of-powers", _parametric("9**9**9"), "path.x"),
    ("power-of-ten-tower", _parametric("t*10**10**10"), "path.x"),
    ("unary-minus-100000", _parametric("-" * 100_000 + "t"), "path.x"),
    ("unary-minus-900", _parametric("-" * 900 + "t"), "path.x"),
    ("deep-calls", _parametric("sin(" * 200 + "t" + ")" * 200), "path.x"),
    ("deep-toml-arrays", DEEP_TOML, "<syntax>"),
]


def _run(path, out, tmp_path):
    return subprocess.run([sys.executable, "-m", "varact.cli", "run", str(path), "--out", str(out),
                           "--no-figures"], cwd=tmp_path, capture_output=True, text=True,
                          check=False, timeout=120)


def _assert_clean_failure(result, path, out, key):
    assert result.returncode == 2, (result.stdout, result.stderr[-2000:])
    assert "Traceback" not in result.stderr
    assert str(path) in result.stderr and key in result.stderr
    assert not out.exists()


#: cases that hang the unfixed loader: run in a subprocess with a timeout (the others run
#: the command in-process, which is faster)
HANGS = {"tower-of-powers", "power-of-ten-tower"}


@pytest.mark.parametrize(("case", "text", "key"), CASES, ids=[c[0] for c in CASES])
def test_hostile_scenario_is_a_clean_fast_error(case, text, key, tmp_path, capsys,
                                                monkeypatch):
    path = tmp_path / f"{case}.toml"
    path.write_text(text, encoding="utf-8")
    out = tmp_path / "out"
    if case in HANGS:
        try:
            result = _run(path, out, tmp_path)
        except subprocess.TimeoutExpired:
            pytest.fail(f"{case}: the loader did not return within 120 s")
    else:
        result = _in_process(path, out, capsys, monkeypatch)
    _assert_clean_failure(result, path, out, key)


def _in_process(path, out, capsys, monkeypatch):
    from varact.cli import main

    monkeypatch.chdir(path.parent)
    try:
        code = main(["run", str(path), "--out", str(out), "--no-figures"])
    except BaseException as error:  # an uncaught error is what the command would print
        code, captured = 1, capsys.readouterr()
        return subprocess.CompletedProcess([], code, captured.out,
                                           captured.err + f"Traceback: {error!r}")
    captured = capsys.readouterr()
    return subprocess.CompletedProcess([], code, captured.out, captured.err)


def test_invalid_utf8_is_a_clean_error_naming_the_file(tmp_path, capsys, monkeypatch):
    path = tmp_path / "latin1.toml"
    path.write_bytes(_parametric("t").encode() + b'\n# caf\xe9 \xff\xfe\n')
    out = tmp_path / "out"
    result = _in_process(path, out, capsys, monkeypatch)
    _assert_clean_failure(result, path, out, "UTF-8")
