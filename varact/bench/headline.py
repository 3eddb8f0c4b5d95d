"""The headline of ``varact bench``: the control step against the bare solver, in one run.

One trajectory is recorded first: crab3 (3 thrusters, +-2 N) following a circle of radius 10 m
at 1 m/s with its heading held at pi/4 (law C with orientation), 100 Hz, ``qp`` with daqp, from
an approach start (the first seconds saturate). Its states, efficiencies and allocation problems
are then replayed, each part timed on the same inputs in the same process:

- ``controller.step``: a fresh :class:`~varact.control.Controller` stepping through the recorded
  states (guidance, problem refill, allocation, target advance);
- the problem of each step from its guidance tasks: built anew (``ProblemBuilder.build``, what a
  caller asking for records gets) and refilled in place (``ProblemWorkspace.refill``, what the
  controller does between law switches);
- ``qp.allocate`` on the recorded, already built problems;
- ``hqp.allocate`` on the same problems (two priority levels);
- the *bare* DAQP solve of the same QPs (what the allocators hand to the solver): a persistent
  ``daqp.Model`` updated and solved (warm-started, as the allocators use it), and the one-shot
  ``daqp.solve``.

Ratios are taken against the persistent-model solve of the same QP (what the allocators call).
The passes are interleaved over several rounds so that a change in machine load hits every row
alike. Wall times (median, 99th percentile) are what the targets are about; the CPU time of the
calling thread (median) is shown too, because on a shared machine the wall time of a longer call
includes the time other processes held the core.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from time import perf_counter, thread_time
from typing import Any

import numpy as np

from varact.bench.timing import summary

__all__ = ["HeadlineRow", "format_headline", "headline"]


@dataclass
class HeadlineRow:
    """One timed quantity: median and 99th percentile [us], its bare reference, the target."""

    label: str
    median_us: float
    p99_us: float
    cpu_median_us: float
    bare_median_us: float | None = None
    bare_p99_us: float | None = None
    target: str = ""

    @property
    def ratio(self) -> float | None:
        """Median over the bare solve's median."""
        if self.bare_median_us is None:
            return None
        return self.median_us / self.bare_median_us


def _recorded(steps: int, solver: str) -> dict[str, Any]:
    """Record the reference trajectory (states, d, problems, QPs) with a records controller."""
    from varact import allocation
    from varact.control import Controller
    from varact.guidance import Circle, FixedHeading, PathFollower
    from varact.plant import crab3
    from varact.plant.integrators import integrate

    vehicle = crab3()
    follower = PathFollower(Circle((0.0, 0.0), 10.0), vehicle.dynamics, speed=1.0,
                            orientation=FixedHeading(math.pi / 4))
    controller = Controller(vehicle, follower, allocation.get("qp", solver=solver),
                            control_rate=100.0, records=True)
    state = np.array([-4.0, -12.0, 0.0, 0.5, 0.0, 0.0])
    controller.reset(state)
    qp = allocation.get("qp", solver=solver)
    hqp = allocation.get("hqp", solver=solver)
    record: dict[str, Any] = {"t": [], "state": [], "d": [], "problem": [], "qp": [], "hqp": [],
                              "tasks": [], "bias": [], "previous": [], "vehicle": vehicle,
                              "modes": set(), "builder": controller.builder}
    previous = np.zeros(vehicle.n_thrusters)
    dt = controller.dt
    for k in range(steps):
        t = k * dt
        d = vehicle.efficiency(t, state)
        record["t"].append(t)
        record["state"].append(state)
        record["d"].append(d)
        record["previous"].append(controller.previous_command)
        record["bias"].append(vehicle.dynamics.bias(state))
        out = controller.step(t, state, d)
        record["tasks"].append(out.stack.tasks)
        record["modes"].add(out.law)
        record["problem"].append(out.problem)
        record["qp"].append(qp.build(out.problem))
        record["hqp"].append(hqp.build(out.problem))
        thrust = vehicle.actuator.apply_checked(out.forces, previous, dt, d).thrust
        state = integrate(lambda time, x, f=thrust: vehicle.derivative(time, x, f), t, state, dt)
        previous = thrust
    record["follower"] = follower
    return record


def _bare_model(qps: list[Any]):
    """A ``call(k)`` solving QP k with one persistent daqp.Model (updated, warm-started)."""
    import daqp

    models: dict[tuple[int, int], Any] = {}
    stacked = []
    for qp in qps:
        nc = qp.C.shape[0]
        bu = np.concatenate((qp.hi, qp.cu)) if nc else np.array(qp.hi)
        bl = np.concatenate((qp.lo, qp.cl)) if nc else np.array(qp.lo)
        stacked.append((qp.H, qp.h, qp.C, bu, bl, nc))

    def call(k: int) -> Any:
        H, h, C, bu, bl, nc = stacked[k % len(stacked)]
        key = (H.shape[0], nc)
        model = models.get(key)
        if model is None:
            model = models[key] = daqp.Model()
            model.setup(H, h, C, bu, bl, np.zeros(bu.size, dtype=np.int32))
        elif nc:
            model.update(H=H, f=h, A=C, bupper=bu, blower=bl)
        else:
            model.update(H=H, f=h, bupper=bu, blower=bl)
        return model.solve()

    def one_shot(k: int) -> Any:
        H, h, C, bu, bl, _ = stacked[k % len(stacked)]
        return daqp.solve(H, h, C, bu, bl, np.zeros(bu.size, dtype=np.int32))

    return call, one_shot


class _Pass:
    """A ``call(k)`` over recorded steps (``steps`` lists the step indices it replays)."""

    def __init__(self, steps: list[int], call) -> None:
        self.steps = steps
        self._call = call

    def __call__(self, k: int) -> Any:
        return self._call(self.steps[k])


def _problem_passes(record: dict[str, Any]) -> tuple[_Pass, _Pass]:
    """Build and refill passes over the recorded steps of the most frequent task structure."""
    from varact.control.workspace import ProblemWorkspace, structure_of

    builder = record["builder"]
    structures = [structure_of(tasks) for tasks in record["tasks"]]
    common = max(set(structures), key=structures.count)
    steps = [k for k, structure in enumerate(structures) if structure == common]
    A = [record["vehicle"].geometry * d for d in record["d"]]
    first = steps[0]
    workspace = ProblemWorkspace(builder, record["tasks"][first], record["bias"][first],
                                 A[first], record["previous"][first], record["d"][first])
    keys = [d.tobytes() for d in record["d"]]
    steps = [k for k in steps if keys[k] == keys[first]]  # the workspace's efficiencies

    def build(k: int) -> Any:
        return builder.build(record["tasks"][k], record["bias"][k], A[k], record["previous"][k],
                             record["d"][k])

    def refill(k: int) -> Any:
        return workspace.refill(record["tasks"][k], record["bias"][k], record["previous"][k])

    return _Pass(steps, build), _Pass(steps, refill)


def _timed(function, count: int) -> np.ndarray:
    """Wall and CPU (this thread) time of each call [us], shape (count, 2)."""
    times = np.empty((count, 2))
    for k in range(count):
        start, cpu = perf_counter(), thread_time()
        function(k)
        times[k] = perf_counter() - start, thread_time() - cpu
    return 1e6 * times


def headline(steps: int = 1500, rounds: int = 3, solver: str = "daqp") -> list[HeadlineRow]:
    """Time the rows described in the module docstring.

    Parameters
    ----------
    steps
        Control steps of the recorded trajectory (replayed once per round and pass).
    rounds
        Interleaved rounds; every row's samples are pooled over them.
    solver
        QP backend of ``qp`` / ``hqp`` (the bare rows always use daqp).
    """
    from varact import allocation
    from varact.control import Controller

    record = _recorded(steps, solver)
    vehicle = record["vehicle"]
    states, ds, ts = record["state"], record["d"], record["t"]
    problems = record["problem"]
    samples: dict[str, list[np.ndarray]] = {key: [] for key in (
        "step", "guidance", "allocation", "build", "refill", "qp", "hqp", "bare_qp",
        "bare_qp_once", "bare_hqp", "bare_hqp_once")}
    build, refill = _problem_passes(record)
    from varact.guidance import PathFollower

    for _ in range(rounds):
        template: PathFollower = record["follower"]
        follower = PathFollower(template.target, vehicle.dynamics, speed=template.speed,
                                orientation=template.law_c.orientation)
        controller = Controller(vehicle, follower, "qp", allocator_options={"solver": solver},
                                control_rate=100.0)
        controller.reset(states[0])
        parts: list[tuple[float, float]] = []

        def step(k: int, c=controller, parts=parts) -> None:
            timings = c.step(ts[k], states[k], ds[k]).timings
            parts.append((timings.guidance, timings.allocation))

        samples["step"].append(_timed(step, steps))
        samples["guidance"].append(1e6 * np.array([(g, g) for g, _ in parts]))
        samples["allocation"].append(1e6 * np.array([(a, a) for _, a in parts]))
        samples["build"].append(_timed(build, len(build.steps)))
        samples["refill"].append(_timed(refill, len(refill.steps)))
        qp = allocation.get("qp", solver=solver)
        samples["qp"].append(_timed(lambda k, a=qp: a.allocate(problems[k]), steps))
        hqp = allocation.get("hqp", solver=solver)
        samples["hqp"].append(_timed(lambda k, a=hqp: a.allocate(problems[k]), steps))
        for name in ("qp", "hqp"):
            warm, once = _bare_model(record[name])
            samples[f"bare_{name}"].append(_timed(warm, steps))
            samples[f"bare_{name}_once"].append(_timed(once, steps))
    pooled = {key: np.concatenate(value) for key, value in samples.items()}
    stats = {key: (*summary(value[:, 0]), float(np.median(value[:, 1])))
             for key, value in pooled.items()}
    modes = ", ".join(sorted(record["modes"]))
    rows = [
        HeadlineRow(f"controller.step (qp/{solver}; law {modes})", *stats["step"],
                    *stats["bare_qp"][:2], "<= 40 us and <= 8x"),
        HeadlineRow("  of which guidance (law selection and tasks)", *stats["guidance"][:2],
                    float("nan")),
        HeadlineRow("  of which problem refill + qp.allocate", *stats["allocation"][:2],
                    float("nan")),
        HeadlineRow("problem from the tasks: ProblemBuilder.build (new objects)", *stats["build"]),
        HeadlineRow("problem from the tasks: ProblemWorkspace.refill (in place; the step "
                    "uses it where the fused qp step does not apply)",
                    *stats["refill"]),
        HeadlineRow(f"qp.allocate, built problem ({solver})", *stats["qp"],
                    *stats["bare_qp"][:2], "<= 3x"),
        HeadlineRow(f"hqp.allocate, two levels ({solver})", *stats["hqp"],
                    *stats["bare_hqp"][:2], "<= 5x"),
        HeadlineRow("bare daqp: Model.update + solve, qp's QP", *stats["bare_qp"]),
        HeadlineRow("bare daqp: daqp.solve (one-shot), qp's QP", *stats["bare_qp_once"]),
        HeadlineRow("bare daqp: Model.update + solve, hqp's QP", *stats["bare_hqp"]),
        HeadlineRow("bare daqp: daqp.solve (one-shot), hqp's QP", *stats["bare_hqp_once"]),
    ]
    return rows


def format_headline(rows: list[HeadlineRow]) -> str:
    """Markdown table of the headline rows."""
    lines = ["| what | median us | p99 us | bare median us | bare p99 us | ratio (median) "
             "| CPU median us | target |", "|---|---:|---:|---:|---:|---:|---:|---|"]
    for row in rows:
        bare = ("-", "-") if row.bare_median_us is None else (
            f"{row.bare_median_us:.1f}", f"{row.bare_p99_us:.1f}")
        ratio = "-" if row.ratio is None else f"{row.ratio:.1f}x"
        cpu = "-" if math.isnan(row.cpu_median_us) else f"{row.cpu_median_us:.1f}"
        lines.append(f"| {row.label} | {row.median_us:.1f} | {row.p99_us:.1f} | {bare[0]} | "
                     f"{bare[1]} | {ratio} | {cpu} | {row.target} |")
    return "\n".join(lines)
