"""Sampled-data error: a law run at a control rate against the same law in continuous time.

:func:`continuous_response` integrates the continuous-time closed loop
(:func:`varact.interop.continuous_closed_loop`, the law evaluated at every instant) with
:func:`control.input_output_response` and a tight-tolerance ``solve_ivp``: the limit the sampled
loop tends to as its rate grows. :func:`sampled_data_error` runs :func:`varact.sim.simulate`
at several control rates and reports, per rate, the largest deviation of ``r`` and ``y1`` from
that limit at the common sample times. With a zero-order hold the deviation is first order in
the control period ``1 / rate``. :func:`discrete_loop_poles` gives the linear view on a line:
the plant linearised and discretised with :func:`control.c2d` (zero-order hold), closed by the
linearised controller, against ``exp(lambda dt)`` of the continuous loop.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import control
import numpy as np
import pandas as pd
from numpy.typing import ArrayLike, NDArray

from varact._validation import check_positive
from varact.interop.linearise import continuous_closed_loop
from varact.plant.actuation import check_efficiency
from varact.plant.vehicle import Vehicle

__all__ = ["continuous_response", "discrete_loop_poles", "sampled_data_error"]


def continuous_response(vehicle: Vehicle, path: Any, law: Any = "auto",
                        allocator: Any = "pinv-zeta", *, initial_state: ArrayLike,
                        initial_s: float | None = None, duration: float,
                        sample_period: float, efficiency: ArrayLike | None = None,
                        rtol: float = 1e-10, atol: float = 1e-12) -> pd.DataFrame:
    """The continuous-time closed loop from ``initial_state``, sampled every ``sample_period``.

    Returns
    -------
    pandas.DataFrame
        Columns ``t, x, y, theta_m, u, v, r, s`` (SI units).
    """
    duration = check_positive("duration", duration)
    period = check_positive("sample_period", sample_period)
    d = check_efficiency(vehicle.efficiency(0.0, None) if efficiency is None else efficiency,
                         vehicle.n_thrusters)
    loop, controller = continuous_closed_loop(vehicle, path, law, allocator, efficiency=d)
    state = vehicle.check_state(initial_state, "initial_state")
    s0 = controller.reset(state, initial_s)
    times = np.arange(round(duration / period) + 1) * period
    inputs = np.vstack([np.zeros((3, times.size)), np.outer(d, np.ones(times.size))])
    response = control.input_output_response(
        loop, times, inputs, np.r_[state, s0], return_states=True,
        solve_ivp_kwargs={"method": "DOP853", "rtol": rtol, "atol": atol})
    frame = pd.DataFrame(response.states.T, columns=["x", "y", "theta_m", "u", "v", "r", "s"])
    frame.insert(0, "t", times)
    return frame


def sampled_data_error(run, rates: Sequence[float], reference: pd.DataFrame,
                       path: Any) -> pd.DataFrame:
    """Deviation of sampled runs from the continuous-time reference, per control rate.

    Parameters
    ----------
    run
        ``run(rate) -> SimulationResult``: the sampled closed loop at ``rate`` [Hz].
    rates
        Control rates [Hz]; each period must be a whole fraction of the reference's.
    reference
        :func:`continuous_response` of the same loop.
    path
        The path (for the cross-track error of the reference).

    Returns
    -------
    pandas.DataFrame
        ``rate`` [Hz], ``dt`` [s], ``r_error`` (max |r - r_c|) [rad/s], ``y1_error``
        (max |y1 - y1_c|) [m], ``order`` (log2 of the error ratio to the previous rate
        over log2 of the rate ratio: 1 for first-order convergence), and ``result``.
    """
    period = float(reference.t.iloc[1] - reference.t.iloc[0])
    y1_ref = np.array([_cross_track(path, x, y, s)
                       for x, y, s in reference[["x", "y", "s"]].to_numpy()])
    rows = []
    for rate in rates:
        rate = check_positive("rate", rate)
        stride = round(period * rate)
        if stride < 1 or abs(stride / rate - period) > 1e-9 * period:
            raise ValueError(f"rate {rate:g} Hz does not sample the reference every "
                             f"{period:g} s")
        result = run(rate)
        frame = result.timeseries
        r = frame["r"].to_numpy()[::stride]
        y1 = frame["y1"].to_numpy()[::stride]
        count = min(r.size, len(reference))
        rows.append({"rate": rate, "dt": 1.0 / rate,
                     "r_error": float(np.abs(r[:count] - reference.r.to_numpy()[:count]).max()),
                     "y1_error": float(np.abs(y1[:count] - y1_ref[:count]).max()),
                     "result": result})
    table = pd.DataFrame(rows)
    ratio = np.log2(table.r_error.shift(1) / table.r_error) / np.log2(table.rate / table.rate
                                                                       .shift(1))
    table.insert(4, "order", ratio)
    return table


def _cross_track(path: Any, x: float, y: float, s: float) -> float:
    point = path.evaluate(s)
    return float(-np.sin(point.heading) * (x - point.x) + np.cos(point.heading) * (y - point.y))


def discrete_loop_poles(vehicle: Vehicle, path: Any, law: Any = "auto",
                        allocator: Any = "pinv-zeta", *, control_rate: float,
                        efficiency: ArrayLike | None = None, speed: float = 1.0,
                        eps: float = 1e-7) -> tuple[NDArray[np.complex128],
                                                    NDArray[np.complex128]]:
    """Poles of the sampled loop on a line, and the continuous loop's mapped by ``exp(l dt)``.

    The plant (:meth:`Vehicle.to_iosystem`) and the continuous controller are linearised
    (:func:`control.linearize`) in physical coordinates about steady motion along the line
    (invariant under translation along it); the plant is discretised with
    :func:`control.c2d` (zero-order hold) at ``dt = 1 / control_rate`` and closed by the
    controller's gain, the target advancing by explicit Euler as in the sampled loop.

    Returns
    -------
    discrete, mapped
        Eigenvalues (z-plane) of the sampled loop and ``exp(lambda dt)`` of the continuous
        loop, both sorted by modulus (one of each is the translation mode z = 1).
    """
    from varact.interop.controller import (
        SteppedController,
        continuous_controller_iosystem,
        law_controller,
    )

    dt = 1.0 / check_positive("control_rate", control_rate)
    d = check_efficiency(vehicle.efficiency(0.0, None) if efficiency is None else efficiency,
                         vehicle.n_thrusters)
    n = vehicle.n_thrusters
    point = path.evaluate(0.5 * path.length)
    if abs(point.curvature) > 0.0:
        raise ValueError("discrete_loop_poles works on a line (a time-invariant linearisation "
                         "in physical coordinates)")
    state = np.array([point.x, point.y, point.heading, speed, 0.0, 0.0])
    stepped = SteppedController(law_controller(vehicle, path, law, allocator,
                                               control_rate=None))
    stepped.reset(state, point.s)
    ctrl = continuous_controller_iosystem(stepped)
    u0 = np.r_[state, d]
    forces = ctrl.output(0.0, [point.s], u0)
    plant = vehicle.to_iosystem(efficiency=d)
    P = control.linearize(plant, state, forces, eps=eps)
    # the controller seen from the state alone (the efficiencies held at d)
    law_only = control.nlsys(lambda t, x, u, p: ctrl.updfcn(t, x, np.r_[u, d], p),
                             lambda t, x, u, p: ctrl.outfcn(t, x, np.r_[u, d], p),
                             inputs=6, outputs=n, states=1)
    K = control.linearize(law_only, [point.s], state, eps=eps)
    # continuous loop: [X; s]
    A_c = np.block([[P.A + P.B @ K.D[:, :6], P.B @ K.C], [K.B[:, :6], K.A]])
    Pd = control.c2d(control.ss(P.A, P.B, np.eye(6), np.zeros((6, n))), dt, method="zoh")
    A_d = np.block([[Pd.A + Pd.B @ K.D[:, :6], Pd.B @ K.C],
                    [dt * K.B[:, :6], np.eye(1) + dt * K.A]])
    discrete = np.linalg.eigvals(A_d)
    mapped = np.exp(np.linalg.eigvals(A_c) * dt)
    return discrete[np.argsort(np.abs(discrete))], mapped[np.argsort(np.abs(mapped))]
