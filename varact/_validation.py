"""Input checks shared by every part of varact.

Each function raises :class:`varact.errors.ValidationError` (a ``ValueError``) naming the
parameter, what was expected and what was found; none of them clips or repairs a value.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from varact.errors import Described, ValidationError

_FLOAT = np.dtype(np.float64)
_SUM = np.add.reduce  # ndarray.sum without its Python wrapper

__all__ = [
    "as_finite_array",
    "as_finite_float",
    "check_in_interval",
    "check_nonnegative",
    "check_positive",
    "check_positive_definite",
]


def as_finite_float(name: str, value: Any) -> float:
    """Return ``value`` as a finite float, or raise naming ``name``."""
    if isinstance(value, bool):
        raise ValidationError(name, "a finite real number", value)
    try:
        number = float(value)
    except (TypeError, ValueError):
        raise ValidationError(name, "a finite real number", value) from None
    if not math.isfinite(number):
        raise ValidationError(name, "a finite real number", value)
    return number


def as_finite_array(
    name: str,
    value: ArrayLike,
    shape: Sequence[int | None] | None = None,
    *,
    allow_inf: bool = False,
) -> NDArray[np.float64]:
    """Return ``value`` as a float array, checking finiteness and shape.

    Parameters
    ----------
    name
        Parameter name for the error message.
    value
        Anything :func:`numpy.asarray` accepts.
    shape
        Expected shape; ``None`` entries accept any length on that axis.
    allow_inf
        Accept +-inf (never NaN), e.g. for unbounded limits.
    """
    if type(value) is np.ndarray and shape is not None \
            and (value.dtype is _FLOAT or value.dtype == _FLOAT):
        # fast path for the control loop: a float array of the right shape whose sum is
        # finite has no NaN or inf (an overflowing sum falls through to the full check)
        got = value.shape
        fits = len(got) == len(shape)
        if fits:
            for have, want in zip(got, shape, strict=True):
                if want is not None and have != want:
                    fits = False
                    break
        if fits:
            total = float(_SUM(value, None))
            if total - total == 0.0:
                return value
    if np.iscomplexobj(value):  # asarray(dtype=float) would silently drop the imaginary part
        complex_array = np.asarray(value)
        if (complex_array.imag != 0).any():
            raise ValidationError(name, "an array of real numbers", value,
                                  "Complex values have no meaning here: pass real ones.")
        value = complex_array.real
    try:
        array = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ValidationError(name, "an array of real numbers", value) from None
    if shape is not None:
        ok = array.ndim == len(shape) and all(
            want is None or got == want for got, want in zip(array.shape, shape, strict=False)
        )
        if not ok:
            parts = ["any" if s is None else str(s) for s in shape]
            wanted = "(" + ", ".join(parts) + ("," if len(parts) == 1 else "") + ")"
            raise ValidationError(name, f"an array of shape {wanted}",
                                  Described(f"shape {array.shape}"))
    if allow_inf:
        if np.isnan(array).any():
            raise ValidationError(name, "no NaN entries", array)
    elif not np.isfinite(array).all():
        raise ValidationError(name, "finite entries (no NaN or inf)", array)
    return array


def check_positive(name: str, value: Any) -> float:
    """Return ``value`` as a float > 0."""
    number = as_finite_float(name, value)
    if number <= 0:
        raise ValidationError(name, "a finite number > 0", value)
    return number


def check_nonnegative(name: str, value: Any) -> float:
    """Return ``value`` as a float >= 0."""
    number = as_finite_float(name, value)
    if number < 0:
        raise ValidationError(name, "a finite number >= 0", value)
    return number


def check_in_interval(
    name: str,
    value: Any,
    low: float,
    high: float,
    *,
    low_open: bool = False,
    high_open: bool = False,
) -> float:
    """Return ``value`` as a float inside the interval, open or closed at each end."""
    number = as_finite_float(name, value)
    too_low = number <= low if low_open else number < low
    too_high = number >= high if high_open else number > high
    if too_low or too_high:
        interval = f"{'(' if low_open else '['}{low:g}, {high:g}{')' if high_open else ']'}"
        raise ValidationError(name, f"a number in {interval}", value)
    return number


def check_positive_definite(name: str, matrix: ArrayLike, size: int) -> NDArray[np.float64]:
    """Return a (size x size) matrix after checking it is finite and positive definite.

    A non-symmetric matrix is accepted when its symmetric part is positive definite (as for
    a rigid-body plus added-mass matrix with small asymmetries), which makes it invertible.
    """
    array = as_finite_array(name, matrix, (size, size))
    symmetric = 0.5 * (array + array.T)
    eigenvalues = np.linalg.eigvalsh(symmetric)
    if eigenvalues.min() <= 0:
        raise ValidationError(
            name,
            "a positive-definite matrix",
            Described(f"smallest eigenvalue of its symmetric part {eigenvalues.min():.6g}"),
            "Masses and inertias must be positive; added mass enters as minus the derivative "
            "(M = M_RB - diag(X_udot, Y_vdot, N_rdot)).",
        )
    return array
