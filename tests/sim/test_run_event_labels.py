"""`varact run` prints a thruster coming back as a recovery, not as a fault."""

from __future__ import annotations

import re

from varact import cli


def test_run_prints_recovery_for_a_thruster_that_comes_back(tmp_path, capsys):
    status = cli.main(["run", "crab3-outage-return", "--out", str(tmp_path / "out"),
                       "--no-figures", "--duration", "30"])
    assert status == 0
    lines = [line for line in capsys.readouterr().out.splitlines()
             if re.match(r"\s+t =\s+[\d.]+ s", line)]
    kinds = {float(re.search(r"t =\s+([\d.]+) s", line).group(1)): line.split()[4]
             for line in lines if line.split()[4] in ("fault", "recovery")}
    # the scenario's schedule: T1 off until 10 s (it comes back), T2 lost at 25 s
    assert kinds == {10.0: "recovery", 25.0: "fault"}, lines
