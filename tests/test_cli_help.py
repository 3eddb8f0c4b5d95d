import subprocess
import sys


def test_console_script_prints_help():
    result = subprocess.run([sys.executable, "-m", "varact.cli", "--help"], capture_output=True,
                            text=True, check=False)
    assert result.returncode == 0
    assert "usage: varact" in result.stdout


def test_version():
    from varact import __version__
    from varact.cli import main

    try:
        main(["--version"])
    except SystemExit as stop:
        assert stop.code == 0
    assert __version__.count(".") == 2
