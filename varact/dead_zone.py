"""The dead zone, defined once: the actuator, the allocators and the metrics all use this module.

A thruster with dead zone ``z >= 0`` [N] produces no thrust for a command with ``|f| < z``, and
the commanded thrust for ``f = 0`` or ``|f| >= z``: the edge ``|f| = z`` produces thrust.

The allocators work in scaled variables ``x = f / s``; an optimum on the edge ``x = z / s``
maps back to ``(z / s) * s``, which is one ulp below ``z`` for about 5 % of the (z, s) pairs, and
the whole thrust would be lost. :func:`snap_to_edge` puts such a value (and one just above the
edge) exactly onto ``+-z``.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = ["EDGE_RTOL", "apply_dead_zone", "inside_dead_zone", "snap_to_edge"]

Array = NDArray[np.float64]

#: A value with ``|f| = z (1 +- EDGE_RTOL)`` is on the edge (the allocators' search tolerance).
EDGE_RTOL = 1e-9


def inside_dead_zone(force: ArrayLike, zone: ArrayLike) -> NDArray[np.bool_]:
    """Where a force produces no thrust although it is not 0: ``0 < |f| < z``.

    Parameters
    ----------
    force
        Commanded forces [N].
    zone
        Dead zones ``z`` [N] (broadcast against ``force``).
    """
    f = np.asarray(force, dtype=float)
    return (np.abs(f) < np.asarray(zone, dtype=float)) & (f != 0.0)


def apply_dead_zone(force: ArrayLike, zone: ArrayLike) -> Array:
    """Return the thrust produced: ``f``, or 0 where :func:`inside_dead_zone` [N]."""
    f = np.asarray(force, dtype=float)
    inside = inside_dead_zone(f, zone)
    return np.where(inside, 0.0, f) if inside.any() else f


def snap_to_edge(
    force: ArrayLike,
    zone: ArrayLike,
    lower: ArrayLike | None = None,
    upper: ArrayLike | None = None,
    rtol: float = EDGE_RTOL,
) -> Array:
    """Return ``force`` with values at a dead-zone edge moved exactly onto ``+-z``.

    A value with ``z (1 - rtol) <= |f| <= z (1 + rtol)`` becomes ``copysign(z, f)`` when that
    lies within ``[lower, upper]`` (default: no bounds); anything else is returned unchanged (a
    new array only when something moved).

    Parameters
    ----------
    force
        Forces [N], shape (n,).
    zone
        Dead zones [N], shape (n,) or scalar.
    lower, upper
        Bounds the snapped values must respect [N] (e.g. the rate-limit window).
    rtol
        Relative width of the edge band.
    """
    f = np.asarray(force, dtype=float)
    z = np.broadcast_to(np.asarray(zone, dtype=float), f.shape)
    magnitude = np.abs(f)
    near = (magnitude <= z * (1.0 + rtol)) & (magnitude >= z * (1.0 - rtol)) & (magnitude != z)
    if not near.any():
        return f
    edge = np.copysign(z, f)
    if lower is not None:
        near &= edge >= np.asarray(lower, dtype=float)
    if upper is not None:
        near &= edge <= np.asarray(upper, dtype=float)
    return np.where(near, edge, f)
