"""An adaptive observer of an unknown, constant and uniform current.

The guidance works on the velocity over ground; what a current changes is the force the
vehicle needs (the bias ``n_c(x, V_c)`` of Fossen's relative-velocity model). This observer
estimates the inertial current ``V_c = (V_x, V_y)`` [m/s] from how the measured velocity
departs from what the model predicts with the thrust that was commanded, and hands the
controller :class:`~varact.plant.KnownCurrentModel` of its estimate (certainty equivalence).

Each control step ``k`` (period ``h``), with the state ``x_k``, the generalised force ``tau_k``
held over the period and the estimate ``V_k``:

1. *predict*: ``x_pred = F_h(x_k, tau_k, V_k)``, one RK4 step (or ``substeps``) of the model
   in the current ``V_k`` (what the plant would do if the estimate were the current);
2. *innovation*: at the next step, ``e = nu_{k+1} - nu_pred`` (3,) [m/s, m/s, rad/s];
3. *sensitivity*: ``H = -h M^-1 (d n_c / d V_c)(x_k, V_k)`` (3 x 2), the first-order change of
   the predicted velocity with the current;
4. *update*: ``V_{k+1} = V_k + mu H^+ e`` (a relaxed Gauss-Newton step) with
   ``mu = 1 - exp(-h / time_constant)``.

The estimation error ``V_c - V_k`` then shrinks by ``(1 - mu)`` per step to first order,
whatever the controller does, as long as ``H`` keeps full column rank (the current acts on the
vehicle through damping: nonzero linear damping, or motion through the water with quadratic
damping). A frictionless rigid body feels no current: ``H = 0`` and the estimate stays where it
is. Derivation, conditions and measurements: ``docs/currents.md`` ("Unknown current: the
estimator").
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from varact._validation import as_finite_array, check_positive
from varact.errors import ValidationError
from varact.plant.current import CurrentField
from varact.plant.derivative import PlanarDerivative
from varact.plant.dynamics.base import Dynamics
from varact.plant.dynamics.known_current import KnownCurrentModel
from varact.plant.integrators import rk4_step_floats

__all__ = ["CurrentEstimate", "CurrentObserver"]

Array = NDArray[np.float64]

#: rotation by -90 deg in the body plane: nu_c_dot = r S nu_c for a constant inertial current
_S = np.array([[0.0, 1.0], [-1.0, 0.0]])


class CurrentEstimate(CurrentField):
    """A steady, uniform current whose value an observer updates in place [m/s].

    The controller's model (:class:`~varact.plant.KnownCurrentModel`) and the guidance hold
    this object, so every one of them sees the newest estimate.
    """

    def __init__(self, velocity: ArrayLike = (0.0, 0.0)):
        self._velocity = as_finite_array("initial_current", velocity, (2,)).copy()

    @property
    def is_steady_uniform(self) -> bool:
        """Always true: the estimate is one constant vector at a time."""
        return True

    def velocity(self, t: float, position: Array) -> Array:
        """Return the estimated ``(V_x, V_y)`` [m/s] (a copy)."""
        return self._velocity.copy()

    def rate(self, t: float, position: Array, ground_velocity: Array) -> Array:
        """Return zero [m/s^2]: the estimated current is constant."""
        return np.zeros(2)

    def set(self, velocity: Array) -> None:
        """Replace the estimate (no check: the observer's own arithmetic)."""
        self._velocity[:] = velocity

    def __repr__(self) -> str:
        return f"CurrentEstimate(velocity={self._velocity.tolist()})"


class CurrentObserver:
    """Estimate an unknown constant current from the velocity prediction error.

    Parameters
    ----------
    dynamics
        The vehicle's still-water model (it must separate rigid-body and fluid terms,
        ``supports_current``). The observer's :attr:`model` wraps it. Without it, the
        :class:`~varact.control.Controller` the observer is given to binds it to the
        controller's vehicle model (:meth:`bind`).
    time_constant
        Time constant [s] of the estimation error (to first order it decays as
        ``exp(-t / time_constant)``); larger filters state noise more.
    initial_current
        The estimate at start and after :meth:`reset`, ``(V_x, V_y)`` [m/s].
    substeps
        RK4 steps per control period in the prediction (match the plant's integration).
    rcond
        Singular values of the sensitivity below ``rcond`` times the largest are treated as
        zero: a direction in which the current does not act is not updated.

    Attributes
    ----------
    model : KnownCurrentModel | None
        ``dynamics`` in the estimated current: give it to the guidance and the problem builder
        (a :class:`~varact.control.Controller` built with ``current_observer=`` does). None
        until the observer is bound to a model.
    current : CurrentEstimate
        The estimate the model reads.
    updates : int
        Number of updates since the last reset.
    """

    def __init__(self, dynamics: Dynamics | None = None, time_constant: float = 2.0,
                 initial_current: ArrayLike = (0.0, 0.0), substeps: int = 1,
                 rcond: float = 1e-6):
        self.time_constant = check_positive("time_constant", time_constant)
        self.initial_current = as_finite_array("initial_current", initial_current, (2,)).copy()
        if isinstance(substeps, bool) or not isinstance(substeps, int) or substeps < 1:
            raise ValidationError("substeps", "an integer >= 1", substeps)
        self.substeps = substeps
        self.rcond = check_positive("rcond", rcond)
        self.current = CurrentEstimate(self.initial_current)
        self.dynamics: Dynamics | None = None
        self.model: KnownCurrentModel | None = None
        if dynamics is not None:
            self.bind(dynamics)
        self.reset()

    def bind(self, dynamics: Dynamics) -> KnownCurrentModel:
        """Return :attr:`model`, built on ``dynamics`` if the observer has no model yet.

        An observer built with its own ``dynamics`` keeps it (``dynamics`` is then ignored).
        """
        if self.model is not None:
            return self.model
        if not isinstance(dynamics, Dynamics) or not dynamics.supports_current:
            raise ValidationError("dynamics", "a Dynamics model that separates rigid-body and "
                                  "fluid terms (supports_current)", repr(dynamics))
        self.dynamics = dynamics
        self.model = KnownCurrentModel(dynamics, self.current)
        self._M_inv = np.asarray(dynamics.M_inv, dtype=float)
        self._M_A = np.asarray(dynamics.added_mass_matrix, dtype=float)
        self._derivative = PlanarDerivative.of_model(dynamics, self.current)
        return self.model

    # ------------------------------------------------------------------ state
    def reset(self) -> None:
        """Back to the initial estimate, with no previous step."""
        self.current.set(self.initial_current)
        self._last: tuple[float, Array] | None = None
        self.updates = 0
        self.last_innovation: Array | None = None

    @property
    def estimate(self) -> Array:
        """The estimated inertial current ``(V_x, V_y)`` [m/s] (a copy)."""
        return self.current.velocity(0.0, np.zeros(2))

    # ------------------------------------------------------------------ model
    def sensitivity(self, state: Array, current: Array | None = None) -> Array:
        """Return ``d n_c / d V_c`` (3 x 2) [N s/m, N s/m, N s] at ``state`` and a current.

        With ``nu_c = P R^T V_c`` and ``nu_c_dot = r P S R^T V_c`` (``P`` the 3 x 2 embedding,
        ``S`` the rotation by -90 deg), ``n_c = C_RB(nu) nu + n_fluid(nu - nu_c) - M_A nu_c_dot``
        gives ``d n_c / d V_c = -(F(nu_r) P + r M_A P S) R^T`` with ``F`` the Jacobian of the
        fluid part. ``current`` defaults to the estimate.
        """
        V = self.current._velocity if current is None else current
        theta, u, v, r = state[2], state[3], state[4], state[5]
        c, s = math.cos(theta), math.sin(theta)
        R_T = np.array([[c, s], [-s, c]])
        nu_c = np.array([R_T[0] @ V, R_T[1] @ V, 0.0])
        nu_r = np.array([u, v, r]) - nu_c
        inner = self.dynamics
        fluid = inner.bias_jacobian(nu_r) - inner.rigid_body_bias_jacobian(nu_r)
        return -(fluid[:, :2] + r * (self._M_A[:, :2] @ _S)) @ R_T

    def predict(self, state: Array, tau: Array, h: float) -> Array:
        """The state after ``h`` [s] with ``tau`` held, in the estimated current (RK4).

        The plant's own derivative (:class:`~varact.plant.derivative.PlanarDerivative`) of
        the inner model in the estimate (a steady uniform current), on floats where the
        model has its float twins, so the prediction is the loop's integration step.
        """
        derivative = self._derivative
        held = tuple(tau.tolist())

        def f(t: float, x: tuple[float, ...]) -> tuple[float, ...]:
            return derivative(t, x, held)

        step = h / self.substeps
        x = tuple(state.tolist())
        for _ in range(self.substeps):
            x = rk4_step_floats(f, 0.0, x, step)
        return np.array(x)

    # ------------------------------------------------------------------ step
    def update(self, t: float, state: Array, previous_command: Array | None,
               actuation: Array | None) -> Array:
        """Update the estimate at time ``t`` [s] from the measured ``state``.

        The previous call's state, the command decided then and held since
        (``previous_command``) and the actuation matrix it was allocated with give the
        prediction of ``state``; its velocity error updates the estimate.

        Parameters
        ----------
        t
            Time [s] of ``state``.
        state
            The measured ``[x, y, theta_m, u, v, r]`` (finite, shape (6,): the controller has
            checked it).
        previous_command
            The thrust [N] commanded at the previous step and held since (n,).
        actuation
            The actuation matrix ``A = A' diag(d)`` (3 x n) that command was allocated with,
            or None when there was no previous step (then only ``state`` is remembered).

        Returns
        -------
        numpy.ndarray
            The estimate ``(V_x, V_y)`` [m/s] after the update (the observer's own array).
        """
        if self.model is None:
            raise ValidationError("current_observer", "an observer bound to a dynamics model "
                                  "(CurrentObserver(dynamics) or bind(dynamics))", "unbound")
        last = self._last
        V = self.current._velocity
        if last is not None and actuation is not None and previous_command is not None:
            t_last, x_last = last
            h = t - t_last
            if h > 0.0:
                tau = np.asarray(actuation, dtype=float) @ previous_command
                innovation = state[3:6] - self.predict(x_last, tau, h)[3:6]
                H = -h * (self._M_inv @ self.sensitivity(x_last))
                step = np.linalg.lstsq(H, innovation, rcond=self.rcond)[0]
                V += -math.expm1(-h / self.time_constant) * step
                self.updates += 1
                self.last_innovation = innovation
        self._last = (float(t), np.array(state, dtype=float))
        return V

    def __repr__(self) -> str:
        return (f"CurrentObserver({self.dynamics!r}, time_constant={self.time_constant:g} s, "
                f"estimate={self.estimate.tolist()})")

