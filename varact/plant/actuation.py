"""Actuation matrices: the geometric one, A', and the effective one, A = A' diag(d)."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from varact._validation import as_finite_array
from varact.errors import ValidationError
from varact.plant.thruster import Thruster

__all__ = ["actuation_matrix", "check_efficiency", "effective_actuation_matrix"]


def actuation_matrix(thrusters: Sequence[Thruster]) -> NDArray[np.float64]:
    """Return the geometric actuation matrix A' (3 x n) of a set of thrusters.

    Column i is ``[cos a_i, sin a_i, x_i sin a_i - y_i cos a_i]``: surge force [N], sway force
    [N] and yaw moment [N m] per newton of thrust of thruster i.
    """
    thrusters = tuple(thrusters)
    if not thrusters:
        raise ValidationError("thrusters", "at least one Thruster", "an empty sequence")
    for index, thruster in enumerate(thrusters):
        if not isinstance(thruster, Thruster):
            raise ValidationError(f"thrusters[{index}]", "a varact.plant.Thruster", thruster)
    return np.column_stack([thruster.column for thruster in thrusters])


def check_efficiency(efficiency: ArrayLike, n: int, name: str = "efficiency") -> NDArray:
    """Return ``efficiency`` as an (n,) array after checking every entry is in [0, 1]."""
    d = as_finite_array(name, efficiency, (n,))
    bad = (d < 0) | (d > 1)
    if bad.any():
        index = int(np.flatnonzero(bad)[0])
        raise ValidationError(f"{name}[{index}]", "a number in [0, 1]", float(d[index]))
    return d


def effective_actuation_matrix(geometry: ArrayLike, efficiency: ArrayLike) -> NDArray[np.float64]:
    """Return A = A' diag(d), the actuation matrix with efficiencies d in [0, 1].

    Parameters
    ----------
    geometry
        The geometric matrix A' (3 x n or m x n).
    efficiency
        Efficiencies d_i (n,), 1 = nominal, 0 = lost.
    """
    geometry = as_finite_array("geometry", geometry, (None, None))
    d = check_efficiency(efficiency, geometry.shape[1])
    return geometry * d
