"""pinv-clip never commands a lost thruster (issue 11 item 6)."""

from __future__ import annotations

import numpy as np
import pytest

from varact import allocation as al

from .stress import effective_box, random_problem


@pytest.mark.slow
def test_lost_thrusters_get_no_command_over_random_problems():
    allocator = al.get("pinv-clip")
    worst = 0.0
    checked = 0
    for seed in range(3000):
        problem = random_problem(np.random.default_rng(seed))
        lost = problem.efficiency == 0
        if not lost.any():
            continue
        checked += 1
        forces = allocator.allocate(problem).forces
        lo, hi = effective_box(problem)
        # the admissible command nearest to 0 (0 unless the rate-limit window excludes it)
        nearest = np.clip(0.0, lo, hi)
        z = problem.dead_zones
        inside = (nearest != 0) & (np.abs(nearest) < z)
        edge = np.sign(nearest) * z
        nearest = np.where(inside & (lo <= edge) & (edge <= hi), edge, nearest)
        worst = max(worst, float(np.abs(forces[lost] - nearest[lost]).max()))
    assert checked > 1000
    assert worst == 0.0
