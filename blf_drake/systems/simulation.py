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
otherwise run for hours). A run taking more than
:data:`~blf_drake.systems.barrier_monitor.PROGRESS_AFTER_S` shows its
simulated time and steps on a terminal (stderr, in the main process only),
on one line rewritten at most every few seconds and cleared
at the end.

The integrator, its step budget and the loggers' period of a fixed-step
run are :class:`blf_drake.systems.integrators.IntegratorSettings`.
"""

from __future__ import annotations

import dataclasses
import math
import sys
import time
import typing
from collections.abc import Callable, Sequence

import numpy as np
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator
from pydrake.systems.framework import Context, Diagram, System

from blf_drake.formatting import seconds
from blf_drake.law.barriers import BARRIER_CAP_MARGIN
from blf_drake.systems.barrier_monitor import BarrierMonitor, Progress, terminal
from blf_drake.systems.diagram import ClosedLoop
from blf_drake.systems.integrators import IntegratorSettings

STATUSES = ("ok", "constraint_violated", "barrier_crossed", "failed")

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
    #: The step that stopped a barrier design's run past Δ (the monitor's):
    #: {"time", "abs_e_over_delta": every |e_i|/Δ_i there}, else None.
    crossing: dict | None = None
    #: A barrier design's: the ends of the integrator's steps at which the
    #: error the law read was at or past the gain's cap (the monitor's).
    cap_times: np.ndarray | None = None


class LoopSimulator:
    """Drake's Simulator for ``loop``, set up as :func:`Simulate` sets it up:
    the integrator (``ApplySimulatorConfig`` of ``integrator``), the plant
    state (q0, v0), the true arm's changes at t ≤ 0 applied, the
    :class:`~blf_drake.systems.barrier_monitor.BarrierMonitor`.

    Advance it with :meth:`AdvanceTo` (as often as you like; the changes of
    ``plant_changes`` at t > 0 are applied when it passes them, a barrier
    crossing or a spent step budget stops it for good) and read the run with
    :meth:`result`. ``simulator`` is the Drake object (its context, its
    integrator); advance through this class, which applies the changes and
    turns a stop into a status. ``duration``: the run's planned length, if
    known (a change at or past it is not applied; the budget's message
    names it).
    """

    def __init__(
        self,
        loop: ClosedLoop,
        q0: np.ndarray,
        v0: np.ndarray,
        integrator: IntegratorSettings | None = None,
        plant_changes: Sequence[PlantChange] = (),
        progress: bool | None = None,
        duration: float | None = None,
    ):
        integrator = integrator or IntegratorSettings()
        self.loop = loop
        diagram, plant = loop.diagram, loop.plant
        self.simulator = simulator = Simulator(diagram)
        ApplySimulatorConfig(integrator.to_simulator_config(), simulator)
        self._root = root = simulator.get_mutable_context()
        self._plant_context = plant.GetMyMutableContextFromRoot(root)
        plant.SetPositions(self._plant_context, np.asarray(q0, dtype=float))
        plant.SetVelocities(self._plant_context, np.asarray(v0, dtype=float))
        changes = sorted(plant_changes, key=lambda change: change[0])
        initial = [f for t, f in changes if t <= 0.0]
        end = math.inf if duration is None else duration
        self._later = [(float(t), f) for t, f in changes if 0.0 < t < end]
        for f in initial:
            f(plant, self._plant_context)
        if initial:
            SetTrueParameters(diagram, self._plant_context)

        e0 = loop.tracking_error(root)
        Delta = loop.Delta
        if np.any(np.abs(e0) >= Delta):
            i = int(np.argmax(np.abs(e0) / Delta))
            raise ValueError(
                f"initial tracking error |e_{i + 1}(0)| = {abs(e0[i]):.6g} must be "
                f"< Delta_{i + 1} = {Delta[i]:.6g}"
            )
        cap = (1.0 - BARRIER_CAP_MARGIN) * Delta
        if loop.stop_at_barrier and np.any(np.abs(e0) >= cap):
            i = int(np.argmax(np.abs(e0) / Delta))
            raise ValueError(
                f"initial tracking error |e_{i + 1}(0)| = {abs(e0[i]):.9g} is at or "
                f"past the barrier gain's cap (1 - {BARRIER_CAP_MARGIN:g}) "
                f"Delta_{i + 1} = {cap[i]:.9g}, where the law holds its gain: "
                "start inside it"
            )
        self._V_initial = self._lyapunov_value()
        stream = terminal() if progress is None else (sys.stderr if progress else None)
        self._line = (
            None
            if stream is None
            else Progress(loop.name, end, integrator.max_steps, stream)
        )
        self.monitor = BarrierMonitor(
            loop, simulator, duration, integrator.max_steps, self._line
        )
        simulator.set_monitor(self.monitor)
        self._status, self._message = "ok", ""
        self._applied: list[dict] = []
        self._wall_time = 0.0
        self._initialized = False

    @property
    def stopped(self) -> bool:
        """Whether the run was stopped (a crossing, a failure, the budget)."""
        return self._status != "ok" or self.monitor.budget_message is not None

    def _lyapunov_value(self) -> float | None:
        controller = self.loop.controller
        if not hasattr(controller, "CalcLyapunovValue"):
            return None
        return float(
            controller.CalcLyapunovValue(controller.GetMyContextFromRoot(self._root))
        )

    def AdvanceTo(self, t_final: float) -> None:
        """Advances the run to ``t_final`` (nothing once it has stopped)."""
        if self.stopped:
            return
        plant, diagram = self.loop.plant, self.loop.diagram
        start = time.perf_counter()
        try:
            if not self._initialized:
                self._initialized = True
                self.simulator.Initialize()
            # One simulator over all segments: the monitor, the step count and
            # the loggers carry over; only the parameters change between them.
            while self._later and self._later[0][0] < t_final:
                t, f = self._later.pop(0)
                self.simulator.AdvanceTo(t)
                if self.monitor.budget_message is not None:
                    return
                V_before = self._lyapunov_value()
                f(plant, self._plant_context)
                SetTrueParameters(diagram, self._plant_context)
                self._applied.append(
                    {"time": t, "V_before": V_before, "V_after": self._lyapunov_value()}
                )
            self.simulator.AdvanceTo(t_final)
        except RuntimeError as error:
            if self.monitor.crossing_message is not None:
                self._status = "barrier_crossed"
                self._message = self.monitor.crossing_message
            else:
                self._status = "failed"
                self._message = _failure_message(self.loop, self._root, error)
        finally:
            if self._line is not None:
                self._line.clear()
            self._wall_time += time.perf_counter() - start

    def result(self) -> SimulationResult:
        """The run so far: its logs as time series, its status and message."""
        monitor, loop = self.monitor, self.loop
        status, message = self._status, self._message
        if monitor.budget_message is not None:
            status, message = "failed", monitor.budget_message
        if status == "ok" and monitor.first_violation_time is not None:
            status = "constraint_violated"
            first = seconds(monitor.first_violation_time)
            message = f"|e| left the bound first at t = {first} s"
        logs = {name: sink.FindLog(self._root) for name, sink in loop.loggers.items()}
        return SimulationResult(
            design=loop.name,
            Delta=loop.Delta.copy(),
            status=status,
            message=message,
            V_initial=self._V_initial,
            steps=self.simulator.get_num_steps_taken(),
            wall_time_s=self._wall_time,
            first_violation_time=monitor.first_violation_time,
            **_time_series(logs, loop.plant.num_positions()),
            plant_changes=list(self._applied),
            crossing=monitor.crossing,
            cap_times=np.array(monitor.cap_times) if loop.stop_at_barrier else None,
        )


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
    :data:`~blf_drake.systems.barrier_monitor.PROGRESS_AFTER_S` shows its
    progress there.

    ``plant_changes``: (t, f) pairs; each f(plant, plant_context) changes the
    true arm at time t (see the module docstring). Those at t ≤ 0 are applied
    before the run starts (so V(0) is the true arm's); a later one stops the
    simulator at t (``AdvanceTo(t)``), is applied, and the run goes on, with
    V just before and after recorded in ``result.plant_changes``. Changes at
    t ≥ ``duration`` change nothing simulated and are not applied. The same
    as :class:`LoopSimulator` advanced to ``duration`` at once.
    """
    simulator = LoopSimulator(
        loop, q0, v0, integrator, plant_changes, progress, duration=duration
    )
    simulator.AdvanceTo(duration)
    return simulator.result()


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
        f"stopped at t = {seconds(root_context.get_time())} s with "
        f"|e_{i + 1}|/Delta_{i + 1}"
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
