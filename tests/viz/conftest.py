"""Synthetic results for the figure tests (no closed loop needed), Agg backend."""

from __future__ import annotations

import math
from types import SimpleNamespace
from typing import NamedTuple

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402
import pytest  # noqa: E402

from varact.plant import crab3  # noqa: E402
from varact.sim.columns import (  # noqa: E402
    command_column,
    efficiency_column,
    estimate_column,
    saturated_column,
    thrust_column,
)
from varact.sim.result import SimEvent, SimulationResult  # noqa: E402

RADIUS = 10.0
FAULT_TIME = 20.0
LOST = 1  # the thruster lost at FAULT_TIME


class Samples(NamedTuple):
    s: np.ndarray
    x: np.ndarray
    y: np.ndarray
    heading: np.ndarray
    curvature: np.ndarray
    curvature_rate: np.ndarray


class StubCircle:
    """Just what the figures use of a path: ``sample(n)``, ``length``, ``closed``."""

    closed = True

    def __init__(self, radius: float = RADIUS):
        self.radius = radius
        self.length = 2 * math.pi * radius

    def sample(self, n: int = 200) -> Samples:
        s = np.linspace(0.0, self.length, n)
        phi = s / self.radius
        return Samples(s, self.radius * np.cos(phi), self.radius * np.sin(phi),
                       phi + math.pi / 2, np.full(n, 1 / self.radius), np.zeros(n))


def make_result(allocator: str = "qp", duration: float = 40.0, dt: float = 0.1,
                over_limit: bool = False, estimate_lag: float = 0.0,
                law_switch: float | None = None, alloc_scale: float = 50e-6,
                seed: int = 0, label: str = "crab3 circle", path=None) -> SimulationResult:
    """A crab3 converging onto a circle of radius 10 m, losing thruster 1 at 20 s."""
    rng = np.random.default_rng(seed)
    vehicle = crab3()
    t = np.arange(0.0, duration, dt)
    radius = RADIUS + 0.5 * np.exp(-t / 5.0)
    phi = t / RADIUS
    x, y = radius * np.cos(phi), radius * np.sin(phi)
    theta = phi + math.pi / 2 + 0.2 * np.sin(0.3 * t)
    y1 = -(radius - RADIUS)
    delta = -0.8 * np.tanh(1.0 * y1)
    psi = delta + 0.05 * np.exp(-t / 3.0)
    data: dict[str, object] = {
        "t": t, "x": x, "y": y, "theta_m": theta, "u": np.ones_like(t), "v": np.zeros_like(t),
        "r": np.full_like(t, 0.1), "nu": 1.0 - 0.3 * np.exp(-t / 4.0), "beta": np.zeros_like(t),
        "s": RADIUS * phi, "s1": np.zeros_like(t), "y1": y1, "psi": psi, "delta": delta,
        "law": np.where(t < (law_switch or np.inf), "C", "C'"),
    }
    for i in range(vehicle.n_thrusters):
        command = 0.8 * np.sin(0.5 * t + 2 * i) + 0.2
        if over_limit and i == 0:
            command = command * 3.0
        lost = (i == LOST) & (t >= FAULT_TIME)
        efficiency = np.where(lost, 0.0, 1.0)
        thrust = np.clip(command, vehicle.lower[i], vehicle.upper[i])
        data[command_column(i)] = command
        data[thrust_column(i)] = thrust
        data[efficiency_column(i)] = efficiency
        data[estimate_column(i)] = np.where((i == LOST) & (t >= FAULT_TIME + estimate_lag),
                                            0.0, 1.0)
        data[saturated_column(i)] = (command <= vehicle.lower[i]) | (command >= vehicle.upper[i])
    data["alloc_status"] = "optimal"
    data["alloc_time"] = alloc_scale * rng.lognormal(0.0, 0.3, t.size)
    data["alloc_fallback"] = False
    events = [SimEvent(FAULT_TIME, "fault", "thruster T2 lost", {"thruster": LOST})]
    if law_switch is not None:
        events.append(SimEvent(law_switch, "law-switch", "C -> C'", {"from": "C", "to": "C'"}))
    return SimulationResult(
        timeseries=pd.DataFrame(data), events=events, metrics={}, vehicle=vehicle,
        path=StubCircle() if path is None else path, allocator=allocator, dt=dt, label=label)


@pytest.fixture
def result() -> SimulationResult:
    return make_result()


@pytest.fixture
def results() -> list[SimulationResult]:
    return [make_result("pinv-zeta", over_limit=True, estimate_lag=1.0, seed=1),
            make_result("qp", law_switch=30.0, alloc_scale=200e-6, seed=2)]


@pytest.fixture(autouse=True)
def _close_figures():
    yield
    plt.close("all")


@pytest.fixture
def synth() -> SimpleNamespace:
    """The synthetic-result factory and its constants (tests cannot import conftest)."""
    return SimpleNamespace(make=make_result, FAULT_TIME=FAULT_TIME, LOST=LOST, RADIUS=RADIUS,
                           StubCircle=StubCircle)
