"""An independent reference allocator for the guidance tests: exact strict priorities."""

from __future__ import annotations

import numpy as np


def exact_priority_forces(stack, dynamics, A, state):
    """Every task level in turn, exactly where possible (least squares in the null space of
    the levels above); no limits, no effort."""
    M_inv = np.asarray(dynamics.M_inv)
    bias = dynamics.bias(state)
    forces = np.zeros(A.shape[1])
    null = np.eye(A.shape[1])
    for level in stack.priorities:
        S, target, _ = stack.level(level)
        G = S @ M_inv @ A
        residual = target + S @ M_inv @ bias - G @ forces
        step, *_ = np.linalg.lstsq(G @ null, residual, rcond=1e-9)
        forces = forces + null @ step
        null = null @ (np.eye(null.shape[1]) - np.linalg.pinv(G @ null, rcond=1e-9) @ (G @ null))
    return forces
