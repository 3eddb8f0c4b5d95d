"""Seeded environmental disturbances: a generalised force on the body, and noise on the state.

:class:`SinusoidalDisturbance` is a sum of sinusoids ``tau_d(t) = sum_k a_k sin(2 pi f_k t +
phi_k)`` (one amplitude and phase per axis X, Y, N): first-order wave loads at a few wave
frequencies, or, through :meth:`SinusoidalDisturbance.band_limited`, band-limited noise by the
spectral representation (many equally spaced frequencies up to a cut-off, seeded random phases).
It is a smooth function of time, so every integrator (RK4, adaptive) sees the same force.

:class:`StateNoise` is Gaussian noise added to the state handed to the controller, a pure function
of ``(seed, t)`` so that runs are reproducible whatever the order of the calls.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod

import numpy as np
from numpy.typing import ArrayLike, NDArray

from varact._validation import as_finite_array, check_positive
from varact.errors import ValidationError

__all__ = ["Disturbance", "SinusoidalDisturbance", "StateNoise"]

_FRAMES = ("body", "inertial")


def _seed(name: str, seed: object) -> int:
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ValidationError(name, "an integer >= 0", seed)
    return int(seed)


class Disturbance(ABC):
    """A generalised force ``tau_d(t, state) = (X, Y, N)`` on the body [N, N, N m]."""

    @abstractmethod
    def force(self, t: float, state: NDArray[np.float64]) -> NDArray[np.float64]:
        """Return the disturbance in the body frame at time ``t`` [s] and ``state``."""


class SinusoidalDisturbance(Disturbance):
    """A sum of sinusoids ``tau_d(t) = sum_k a_k * sin(2 pi f_k t + phi_k)``.

    Parameters
    ----------
    amplitudes
        ``a_k`` (K x 3): amplitude of each component on X [N], Y [N] and N [N m].
    frequencies
        ``f_k`` (K,) [Hz], >= 0.
    phases
        ``phi_k`` (K x 3) [rad]; default zeros.
    frame
        ``"body"`` (default): ``(X, Y)`` are body axes. ``"inertial"``: ``(X, Y)`` are earth
        axes (a wave from a fixed direction) and are rotated into the body frame with the
        heading; ``N`` is the same in both.
    """

    def __init__(self, amplitudes: ArrayLike, frequencies: ArrayLike,
                 phases: ArrayLike | None = None, frame: str = "body"):
        self.amplitudes = as_finite_array("amplitudes", amplitudes, (None, 3)).copy()
        k = self.amplitudes.shape[0]
        self.frequencies = as_finite_array("frequencies", frequencies, (k,)).copy()
        if np.any(self.frequencies < 0):
            raise ValidationError("frequencies", "frequencies >= 0 Hz", self.frequencies)
        self.phases = (np.zeros((k, 3)) if phases is None
                       else as_finite_array("phases", phases, (k, 3)).copy())
        if frame not in _FRAMES:
            raise ValidationError("frame", f"one of {_FRAMES}", frame)
        self.frame = frame
        self._omega = 2.0 * math.pi * self.frequencies[:, None]

    @classmethod
    def band_limited(cls, std: ArrayLike, cutoff: float, seed: int, components: int = 64,
                     frame: str = "body") -> SinusoidalDisturbance:
        """Band-limited noise of standard deviation ``std`` (3,) [N, N, N m] up to ``cutoff`` [Hz].

        ``components`` frequencies ``f_k = k cutoff / K`` (k = 1..K) with amplitude
        ``std sqrt(2 / K)`` and independent uniform phases drawn from ``seed``: the variance
        over a period ``K / cutoff`` is exactly ``std^2`` and there is no power above the
        cut-off. Axes are independent.
        """
        std = as_finite_array("std", std, (3,))
        if np.any(std < 0):
            raise ValidationError("std", "standard deviations >= 0", std)
        cutoff = check_positive("cutoff", cutoff)
        if isinstance(components, bool) or not isinstance(components, (int, np.integer)) \
                or components < 1:
            raise ValidationError("components", "an integer >= 1", components)
        rng = np.random.default_rng(_seed("seed", seed))
        frequencies = cutoff * np.arange(1, components + 1) / components
        amplitudes = np.tile(std * math.sqrt(2.0 / components), (components, 1))
        phases = rng.uniform(0.0, 2.0 * math.pi, size=(components, 3))
        return cls(amplitudes, frequencies, phases, frame)

    def force(self, t: float, state: NDArray[np.float64]) -> NDArray[np.float64]:
        """Return ``tau_d`` in the body frame [N, N, N m]."""
        total = (self.amplitudes * np.sin(self._omega * t + self.phases)).sum(axis=0)
        if self.frame == "inertial":
            c, s = math.cos(state[2]), math.sin(state[2])
            fx, fy = total[0], total[1]
            total = np.array([c * fx + s * fy, -s * fx + c * fy, total[2]])
        return total

    def __repr__(self) -> str:
        return (f"SinusoidalDisturbance({self.frequencies.size} components, "
                f"frame={self.frame!r})")


class StateNoise:
    """Zero-mean Gaussian noise on the state handed to the controller.

    The sample at time ``t`` depends only on ``(seed, t)`` (rounded to the microsecond), so a
    run is reproducible and two calls at the same time agree.

    Parameters
    ----------
    std
        Standard deviations (6,) of ``[x, y, theta_m, u, v, r]`` [m, m, rad, m/s, m/s, rad/s].
    seed
        Integer >= 0.
    """

    def __init__(self, std: ArrayLike, seed: int):
        self.std = as_finite_array("std", std, (6,)).copy()
        if np.any(self.std < 0):
            raise ValidationError("std", "standard deviations >= 0", self.std)
        self.seed = _seed("seed", seed)

    def sample(self, t: float) -> NDArray[np.float64]:
        """Return the noise (6,) at time ``t`` [s]."""
        tick = int(round(float(t) * 1e6))
        key = 2 * tick if tick >= 0 else -2 * tick - 1
        return self.std * np.random.default_rng([self.seed, key]).standard_normal(6)

    def apply(self, t: float, state: NDArray[np.float64]) -> NDArray[np.float64]:
        """Return ``state + noise(t)`` (a new array; the heading is not wrapped)."""
        return np.asarray(state, dtype=float) + self.sample(t)

    def __repr__(self) -> str:
        return f"StateNoise(std={self.std.tolist()}, seed={self.seed})"
