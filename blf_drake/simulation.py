"""Running a closed loop with Drake's Simulator and collecting its logs.

The default integrator is error-controlled RK3: near the barrier it shrinks
its step and keeps |e| < Δ, where a fixed-step scheme can step straight
across (the gain is undefined there). A monitor checks every accepted step:
a barrier design's run is stopped with an error naming the joint and the
time as soon as any |e_i| ≥ Δ_i; a ``const`` run only records the first
violation and goes on.
"""

from __future__ import annotations

import dataclasses
import time

import numpy as np
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator, SimulatorConfig
from pydrake.systems.framework import EventStatus

from blf_drake.diagram import ClosedLoop

STATUSES = ("ok", "constraint_violated", "barrier_crossed", "failed")


@dataclasses.dataclass
class IntegratorSettings:
    """Which of Drake's integrators steps the closed loop.

    ``scheme`` is a Drake ``SimulatorConfig.integration_scheme`` name;
    with ``error_control`` the step adapts to ``accuracy`` (up to
    ``max_step_size``), without it every step is ``max_step_size``.
    """

    scheme: str = "runge_kutta3"
    accuracy: float = 1e-6
    max_step_size: float = 1e-3
    error_control: bool = True

    def to_simulator_config(self) -> SimulatorConfig:
        return SimulatorConfig(
            integration_scheme=self.scheme,
            max_step_size=self.max_step_size,
            accuracy=self.accuracy,
            use_error_control=self.error_control,
            target_realtime_rate=0.0,
            publish_every_time_step=False,
        )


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


class _BarrierMonitor:
    """Checks |e_i| < Δ_i after every step; see the module docstring."""

    def __init__(self, loop: ClosedLoop):
        self._loop = loop
        self.first_violation_time: float | None = None
        self.crossing_message: str | None = None

    def __call__(self, root_context) -> EventStatus:
        # e = qd − q straight from the source and the plant: reading the
        # controller's port would compute τ once more per step.
        e = self._loop.tracking_error(root_context)
        Delta = self._loop.Delta
        ratio = np.abs(e) / Delta
        if np.all(ratio < 1.0):
            return EventStatus.Succeeded()
        t = root_context.get_time()
        if self.first_violation_time is None:
            self.first_violation_time = t
        if not self._loop.stop_at_barrier and np.all(np.isfinite(e)):
            return EventStatus.Succeeded()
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
) -> SimulationResult:
    """Simulates ``loop`` from plant state (q0, v0) and θ̂(0) for ``duration``."""
    integrator = integrator or IntegratorSettings()
    diagram, plant, controller = loop.diagram, loop.plant, loop.controller
    simulator = Simulator(diagram)
    ApplySimulatorConfig(integrator.to_simulator_config(), simulator)
    root = simulator.get_mutable_context()
    plant_context = plant.GetMyMutableContextFromRoot(root)
    plant.SetPositions(plant_context, np.asarray(q0, dtype=float))
    plant.SetVelocities(plant_context, np.asarray(v0, dtype=float))

    e0 = loop.tracking_error(root)
    Delta = loop.Delta
    if np.any(np.abs(e0) >= Delta):
        i = int(np.argmax(np.abs(e0) / Delta))
        raise ValueError(
            f"initial tracking error |e_{i + 1}(0)| = {abs(e0[i]):.6g} must be "
            f"< Delta_{i + 1} = {Delta[i]:.6g}"
        )
    V_initial = (
        controller.CalcLyapunovValue(controller.GetMyContextFromRoot(root))
        if hasattr(controller, "CalcLyapunovValue")
        else None
    )

    monitor = _BarrierMonitor(loop)
    simulator.set_monitor(monitor)
    status, message = "ok", ""
    start = time.perf_counter()
    try:
        simulator.Initialize()
        simulator.AdvanceTo(duration)
    except RuntimeError as error:
        if monitor.crossing_message is not None:
            status, message = "barrier_crossed", monitor.crossing_message
        else:
            status, message = "failed", _failure_message(loop, root, error)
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
    )
    return result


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
