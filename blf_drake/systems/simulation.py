"""Running a closed loop with Drake's Simulator and collecting its logs.

The default integrator is error-controlled RK3: near the barrier it shrinks
its step and keeps |e| < Δ, where a fixed-step scheme can step straight
across (the gain is undefined there). A monitor checks every accepted step:
a barrier design's run is stopped with an error naming the joint and the
time as soon as any |e_i| ≥ Δ_i; a ``const`` run only records the first
violation and goes on.

A run may change the true arm: ``plant_changes`` of :func:`Simulate` are
(t, f) pairs, f(plant, plant_context) changing the plant's parameters in the
simulation's context at time t (a scaled arm at t = 0, a payload picked up
later). After each, every system that models the true arm for its analysis
(a method ``SetTrueParameters(plant_context)``) is given the new parameters,
so V, V̇ and θ̃ follow the arm actually simulated; τ never reads them.

Every run is bounded: the monitor counts Drake's steps, and a run whose
steps pass ``IntegratorSettings.max_steps`` (default
:data:`blf_drake.systems.integrators.DEFAULT_MAX_STEPS`) stops there, with status
``failed`` and a message saying where it stood (a runaway closed loop, e.g.
a huge Γ or initial velocity, makes the error-controlled step tiny and would
otherwise run for hours). A run taking more than :data:`PROGRESS_AFTER_S` shows its
simulated time and steps on a terminal (stderr, in the main process only),
on one line rewritten at most every :data:`PROGRESS_EVERY_S` and cleared
at the end.

The integrator, its step budget and the loggers' period of a fixed-step
run are :class:`blf_drake.systems.integrators.IntegratorSettings`.
"""

from __future__ import annotations

import dataclasses
import multiprocessing
import sys
import time
import typing
from collections.abc import Callable, Sequence

import numpy as np
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator
from pydrake.systems.framework import Context, Diagram, EventStatus, System

from blf_drake.systems.diagram import ClosedLoop
from blf_drake.systems.integrators import IntegratorSettings

STATUSES = ("ok", "constraint_violated", "barrier_crossed", "failed")
#: A run's progress shows on a terminal once it has taken this long [s],
#: then at most once every PROGRESS_EVERY_S.
PROGRESS_AFTER_S = 3.0
PROGRESS_EVERY_S = 1.0

#: A change of the true arm: (t, f), f(plant, plant_context) at time t.
PlantChange = tuple[float, Callable[[typing.Any, Context], None]]


@dataclasses.dataclass
class SimulationResult:
    """One run: time series sampled by the loggers, and how the run ended."""

    design: str
    Delta: np.ndarray
    status: str
    message: str
    #: V(0) for a controller with a Lyapunov function (else None).
    V_initial: float | None
    steps: int
    wall_time_s: float
    first_violation_time: float | None
    t: np.ndarray
    q: np.ndarray
    v: np.ndarray
    qd: np.ndarray
    qd_dot: np.ndarray
    tau: np.ndarray
    theta_hat: np.ndarray
    e: np.ndarray | None = None
    r: np.ndarray | None = None
    Ke: np.ndarray | None = None
    V: np.ndarray | None = None
    Vdot: np.ndarray | None = None
    #: One entry per change of the true arm applied during the run (t > 0):
    #: {"time", "V_before", "V_after"} (V None without a Lyapunov function).
    #: The sample logged at that time is the one before the change.
    plant_changes: list[dict] = dataclasses.field(default_factory=list)


class _Progress:
    """The simulated time and steps of a long run, on one line of a terminal."""

    def __init__(self, name: str, duration: float, max_steps: int, stream):
        self._text = f"  {name}: t = {{:.4g}} of {duration:g} s, {{}} steps"
        self._text += f" (budget {max_steps})"
        self._stream = stream
        self._next = time.perf_counter() + PROGRESS_AFTER_S
        self._width = 0

    def update(self, t: float, steps: int) -> None:
        now = time.perf_counter()
        if now < self._next:
            return
        self._next = now + PROGRESS_EVERY_S
        line = self._text.format(t, steps)
        self._stream.write("\r" + line.ljust(self._width))
        self._stream.flush()
        self._width = len(line)

    def clear(self) -> None:
        if self._width:
            self._stream.write("\r" + " " * self._width + "\r")
            self._stream.flush()
            self._width = 0


def _terminal():
    """stderr if it is a terminal and this is the main process (not a worker
    of a pool, whose lines would mix with the pool's progress bar), else None."""
    try:
        tty = sys.stderr.isatty()
    except (AttributeError, ValueError):  # replaced, or closed
        return None
    return sys.stderr if tty and multiprocessing.parent_process() is None else None


class BarrierMonitor:
    """A simulator monitor of ``loop``: after every step, the step budget, the
    progress line, and |e_i| < Δ_i (see the module docstring)."""

    def __init__(
        self,
        loop: ClosedLoop,
        simulator: Simulator,
        duration: float,
        max_steps: int,
        progress: _Progress | None = None,
    ):
        self._loop, self._simulator = loop, simulator
        self._duration, self._max_steps = duration, max_steps
        self._progress = progress
        self._last_time = 0.0
        self.first_violation_time: float | None = None
        self.crossing_message: str | None = None
        self.budget_message: str | None = None

    def __call__(self, root_context) -> EventStatus:
        t = root_context.get_time()
        steps = self._simulator.get_num_steps_taken()
        if self._progress is not None:
            self._progress.update(t, steps)
        status = self._check_barrier(root_context, t)
        if status is not None:
            return status
        last_step, self._last_time = t - self._last_time, t
        if steps < self._max_steps:
            return EventStatus.Succeeded()
        self.budget_message = (
            f"stopped at t = {t:.6g} s of {self._duration:g} s: the step budget "
            f"simulator.max_steps = {self._max_steps} is spent (last step "
            f"{last_step:.3g} s)"
        )
        # Named after the diagram: a Python system here crashes pydrake.
        return EventStatus.ReachedTermination(self._loop.diagram, self.budget_message)

    def _check_barrier(self, root_context, t: float) -> EventStatus | None:
        # e = qd − q straight from the source and the plant: reading the
        # controller's port would compute τ once more per step.
        e = self._loop.tracking_error(root_context)
        Delta = self._loop.Delta
        ratio = np.abs(e) / Delta
        if np.all(ratio < 1.0):
            return None
        if self.first_violation_time is None:
            self.first_violation_time = t
        if not self._loop.stop_at_barrier and np.all(np.isfinite(e)):
            return None
        i = int(np.nanargmax(ratio)) if np.any(np.isfinite(ratio)) else 0
        self.crossing_message = (
            f"joint {i + 1} reached the barrier at t = {t:.6g} s: "
            f"|e| = {abs(e[i]):.6g} >= Delta = {Delta[i]:.6g}"
        )
        # Failed() must name a C++ system (the diagram): naming a Python
        # LeafSystem here crashes the process in pydrake 1.51.
        return EventStatus.Failed(self._loop.diagram, self.crossing_message)


def Simulate(
    loop: ClosedLoop,
    duration: float,
    q0: np.ndarray,
    v0: np.ndarray,
    integrator: IntegratorSettings | None = None,
    plant_changes: Sequence[PlantChange] = (),
    progress: bool | None = None,
) -> SimulationResult:
    """Simulates ``loop`` from plant state (q0, v0) and θ̂(0) for ``duration``.

    At most ``integrator.max_steps`` steps (then status 'failed'); with
    ``progress`` (None: when stderr is a terminal) a run taking longer than
    :data:`PROGRESS_AFTER_S` shows its progress there.

    ``plant_changes``: (t, f) pairs; each f(plant, plant_context) changes the
    true arm at time t (see the module docstring). Those at t ≤ 0 are applied
    before the run starts (so V(0) is the true arm's); a later one stops the
    simulator at t (``AdvanceTo(t)``), is applied, and the run goes on, with
    V just before and after recorded in ``result.plant_changes``. Changes at
    t ≥ ``duration`` change nothing simulated and are not applied.
    """
    integrator = integrator or IntegratorSettings()
    diagram, plant, controller = loop.diagram, loop.plant, loop.controller
    simulator = Simulator(diagram)
    ApplySimulatorConfig(integrator.to_simulator_config(), simulator)
    root = simulator.get_mutable_context()
    plant_context = plant.GetMyMutableContextFromRoot(root)
    plant.SetPositions(plant_context, np.asarray(q0, dtype=float))
    plant.SetVelocities(plant_context, np.asarray(v0, dtype=float))
    changes = sorted(plant_changes, key=lambda change: change[0])
    initial = [f for t, f in changes if t <= 0.0]
    later = [(float(t), f) for t, f in changes if 0.0 < t < duration]
    for f in initial:
        f(plant, plant_context)
    if initial:
        SetTrueParameters(diagram, plant_context)

    e0 = loop.tracking_error(root)
    Delta = loop.Delta
    if np.any(np.abs(e0) >= Delta):
        i = int(np.argmax(np.abs(e0) / Delta))
        raise ValueError(
            f"initial tracking error |e_{i + 1}(0)| = {abs(e0[i]):.6g} must be "
            f"< Delta_{i + 1} = {Delta[i]:.6g}"
        )
    has_lyapunov = hasattr(controller, "CalcLyapunovValue")

    def lyapunov_value() -> float | None:
        if not has_lyapunov:
            return None
        return float(
            controller.CalcLyapunovValue(controller.GetMyContextFromRoot(root))
        )

    V_initial = lyapunov_value()

    stream = _terminal() if progress is None else (sys.stderr if progress else None)
    line = (
        None
        if stream is None
        else _Progress(loop.name, duration, integrator.max_steps, stream)
    )
    monitor = BarrierMonitor(loop, simulator, duration, integrator.max_steps, line)
    simulator.set_monitor(monitor)
    status, message = "ok", ""
    applied: list[dict] = []
    start = time.perf_counter()
    try:
        simulator.Initialize()
        # One simulator over all segments: the monitor, the step count and
        # the loggers carry over; only the parameters change between them.
        for t, f in later:
            simulator.AdvanceTo(t)
            if monitor.budget_message is not None:
                break
            V_before = lyapunov_value()
            f(plant, plant_context)
            SetTrueParameters(diagram, plant_context)
            applied.append(
                {"time": t, "V_before": V_before, "V_after": lyapunov_value()}
            )
        else:
            simulator.AdvanceTo(duration)
    except RuntimeError as error:
        if monitor.crossing_message is not None:
            status, message = "barrier_crossed", monitor.crossing_message
        else:
            status, message = "failed", _failure_message(loop, root, error)
    finally:
        if line is not None:
            line.clear()
    if monitor.budget_message is not None:
        status, message = "failed", monitor.budget_message
    wall_time = time.perf_counter() - start
    if status == "ok" and monitor.first_violation_time is not None:
        status = "constraint_violated"
        message = (
            f"|e| left the bound first at t = {monitor.first_violation_time:.6g} s"
        )

    logs = {name: sink.FindLog(root) for name, sink in loop.loggers.items()}
    result = SimulationResult(
        design=loop.name,
        Delta=Delta.copy(),
        status=status,
        message=message,
        V_initial=V_initial,
        steps=simulator.get_num_steps_taken(),
        wall_time_s=wall_time,
        first_violation_time=monitor.first_violation_time,
        **_time_series(logs, plant.num_positions()),
        plant_changes=applied,
    )
    return result


def SetTrueParameters(system: System, plant_context: Context) -> None:
    """Gives ``plant_context``'s parameters to every analysis model in ``system``.

    Calls ``SetTrueParameters(plant_context)`` of ``system`` and of every
    system inside it (recursively through sub-diagrams) that has one: the
    controllers whose V, V̇ and θ̃ need the true arm. Diagrams are only
    searched (a wrapper such as FaultyController forwards attributes to its
    controller, which is reached inside it).
    """
    if isinstance(system, Diagram):
        for subsystem in system.GetSystems():
            SetTrueParameters(subsystem, plant_context)
    elif hasattr(system, "SetTrueParameters"):
        system.SetTrueParameters(plant_context)


def _failure_message(loop: ClosedLoop, root_context, error: Exception) -> str:
    """Drake's reason, with where the error stood when the run stopped."""
    e = loop.tracking_error(root_context)
    ratio = np.abs(e) / loop.Delta
    i = int(np.nanargmax(ratio)) if np.any(np.isfinite(ratio)) else 0
    reason = str(error).strip().splitlines()[0] if str(error).strip() else repr(error)
    return (
        f"stopped at t = {root_context.get_time():.6g} s with |e_{i + 1}|/Delta_{i + 1}"
        f" = {ratio[i]:.6g}: {reason}"
    )


def _time_series(logs: dict, n: int) -> dict[str, np.ndarray | None]:
    if "state" not in logs:
        empty = np.zeros((0, n))
        return dict(
            t=np.zeros(0),
            q=empty,
            v=empty,
            qd=empty,
            qd_dot=empty,
            tau=empty,
            theta_hat=np.zeros((0, 0)),
        )
    state = logs["state"].data().T
    desired = logs["desired_state"].data().T

    def series(name, squeeze=False):
        if name not in logs:
            return None
        data = logs[name].data().T
        return data[:, 0] if squeeze else data

    return dict(
        t=logs["state"].sample_times().copy(),
        q=state[:, :n],
        v=state[:, n:],
        qd=desired[:, :n],
        qd_dot=desired[:, n:],
        tau=series("generalized_force"),
        theta_hat=series("estimated_parameters"),
        e=series("tracking_error"),
        r=series("filtered_error"),
        Ke=series("barrier_gain"),
        V=series("lyapunov_value", squeeze=True),
        Vdot=series("lyapunov_rate", squeeze=True),
    )
