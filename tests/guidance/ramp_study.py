"""Switched selector against the unified law on 10 s ramps of lateral thrust 1 -> 0 (issue 12).

"Lateral thrust" is the sway row of the actuation matrix: ``A(t) = diag(1, lam(t), 1) A'``
with ``lam`` ramping 1 -> 0 between ``t0`` and ``t0 + 10 s``, for guidance and plant alike (the
thrusters lose their sideways effect, as tunnel thrusters do at speed). At the end only force
along body x and moment remain: law C' for the seed AUV and the twin propeller (plus a bow
thruster, so it has lateral thrust to lose), the vectoring law for crab3 (frictionless, no
preferential direction).

Metrics, after the ramp starts: largest command step [N] (and as a fraction of rate * dt),
largest |y1| [m] (the cross-track transient), and the energy proxy
``sum_i sum_k |f_i|^1.5 dt`` [N^1.5 s] of :func:`varact.sim.metrics.energy_proxy`.

Run ``python -m tests.guidance.ramp_study`` for the table.
"""

from __future__ import annotations

import math

import numpy as np

from varact import allocation
from varact.allocation import ProblemBuilder
from varact.guidance import Circle, PathFollower
from varact.plant import Thruster, Vehicle, crab3, seed_auv, twin_propeller
from varact.plant.integrators import integrate


def twin_with_bow() -> Vehicle:
    """The twin propeller plus a sideways bow thruster (x = 0.8 m, +-50 N)."""
    twin = twin_propeller()
    bow = Thruster(0.8, 0.0, math.pi / 2, f_min=-50.0, f_max=50.0, rate_limit=200.0,
                   name="bow")
    return Vehicle([*twin.thrusters, bow], twin.dynamics, name="twin+bow")


CASES = {
    # name: (vehicle factory, path, initial state, speed)
    "seed_auv": (seed_auv, Circle((0.0, 0.0), 30.0), (30.0, 0.0, math.pi / 2, 1.0, 0.0, 0.0),
                 1.0),
    "twin_propeller": (twin_with_bow, Circle((0.0, 0.0), 30.0),
                       (30.0, 0.0, math.pi / 2, 1.5, 0.0, 0.0), 1.5),
    "crab3": (crab3, Circle((0.0, 0.0), 10.0), (10.0, 0.0, math.pi / 2, 1.0, 0.0, 0.0), 1.0),
}


def run(case: str, unified: bool, t0: float = 10.0, ramp: float = 10.0,
        duration: float = 40.0, dt: float = 0.01, allocator: str = "qp") -> dict:
    """One closed-loop run; returns the metrics and the time series (arrays)."""
    factory, path, start, speed = CASES[case]
    vehicle = factory()
    follower = PathFollower(path, vehicle.dynamics, speed=speed, unified=unified,
                            thruster_names=vehicle.thruster_names)
    solver = allocation.get(allocator)
    builder = ProblemBuilder(vehicle.lower, vehicle.upper, M_inv=vehicle.dynamics.M_inv,
                             dead_zones=vehicle.dead_zones, rate_limits=vehicle.rate_limits,
                             dt=dt)
    state = np.array(start, dtype=float)
    follower.reset(state)
    n = vehicle.n_thrusters
    command = np.zeros(n)
    thrust = np.zeros(n)
    ones = np.ones(n)
    steps = round(duration / dt)
    log = {"t": np.zeros(steps), "y1": np.zeros(steps), "command": np.zeros((steps, n)),
           "thrust": np.zeros((steps, n)), "lambda": np.full(steps, np.nan)}
    modes: list[str] = []
    for k in range(steps):
        t = k * dt
        lam = float(np.clip(1.0 - (t - t0) / ramp, 0.0, 1.0))
        A = vehicle.geometry.copy()
        A[1] *= lam
        stack = follower.tasks(t, state, A, vehicle.lower, vehicle.upper)
        if len(stack):
            problem = builder.build(stack, vehicle.dynamics.bias(state), A, command, ones)
            new = solver.allocate(problem).forces
        else:
            new = np.clip(np.zeros(n), command - vehicle.rate_limits * dt,
                          command + vehicle.rate_limits * dt)
        thrust = vehicle.actuator.apply_checked(new, thrust, dt, ones).thrust
        command = new
        log["t"][k], log["y1"][k] = t, stack.errors.y1
        log["command"][k], log["thrust"][k] = command, thrust
        log["lambda"][k] = stack.info.get("lambda", np.nan)
        modes.append(follower.mode or "")
        tau = A @ thrust

        def derivative(time, z, tau=tau):
            c, s = math.cos(z[2]), math.sin(z[2])
            nu_dot = vehicle.dynamics.accelerations(z, tau)
            return np.array([z[3] * c - z[4] * s, z[3] * s + z[4] * c, z[5], *nu_dot])

        state_before = state
        state = integrate(derivative, t, state, dt, method="rk4")
        follower.advance(state_before, dt, stack.errors.s_dot)
    after = log["t"] >= t0
    steps_taken = np.abs(np.diff(log["command"], axis=0))
    step_fraction = steps_taken / (vehicle.rate_limits * dt)
    return {
        "max_command_step": float(steps_taken[after[1:]].max()),
        "max_step_fraction": float(step_fraction[after[1:]].max()),
        "transient": float(np.abs(log["y1"][after]).max()),
        "final_y1": float(abs(log["y1"][-1])),
        "energy": float((np.abs(log["thrust"][after]) ** 1.5).sum() * dt),
        "modes": list(dict.fromkeys(modes)),
        "finite": bool(np.isfinite(log["y1"]).all()),
        "log": log,
    }


def table(cases=tuple(CASES)) -> str:
    """The comparison as a Markdown table."""
    lines = ["| vehicle | law | largest command step [N] (x rate dt) | max abs y1 after "
             "ramp start [m] | abs y1 at 40 s [m] | energy [N^1.5 s] | modes |",
             "|---|---|---|---|---|---|---|"]
    for case in cases:
        for unified in (False, True):
            m = run(case, unified)
            lines.append(f"| {case} | {'unified' if unified else 'switched'} | "
                         f"{m['max_command_step']:.4g} ({m['max_step_fraction']:.2f}) | "
                         f"{m['transient']:.4g} | {m['final_y1']:.3g} | {m['energy']:.5g} | "
                         f"{' -> '.join(m['modes'])} |")
    return "\n".join(lines)


if __name__ == "__main__":  # pragma: no cover - report
    print(table())
