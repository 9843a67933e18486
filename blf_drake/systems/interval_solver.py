"""The closed loop solved again over a stretch of a run, from a logged state.

A run's log holds its state every log period; between two samples it holds
nothing. Where the samples cannot show that the solution was accurate (V̇
changes faster than the log resolves, near the barrier), the stretch is
solved again from its logged start with an error-controlled integrator at a
tighter accuracy (:data:`REFERENCE_ACCURACY`) and the two ends compared
(:func:`blf_drake.analysis.solution.solution_accuracy`).

:class:`IntervalSolver` does it on a closed loop of the run's design built
without loggers: from (t0, q, v, θ̂) it sets the true arm in force after t0
(the ``plant_changes`` of :func:`~blf_drake.systems.simulation.Simulate` at
or before t0, in order), the measurement noise sample in force, advances to
t1 (applying the changes in between) and returns the state, V and the
largest |e_i|/Δ_i it passed (:class:`IntervalEnd`).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence

import numpy as np
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator
from pydrake.systems.framework import EventStatus

from blf_drake.systems.diagram import ClosedLoop
from blf_drake.systems.faults import FaultyController
from blf_drake.systems.integrators import IntegratorSettings
from blf_drake.systems.simulation import PlantChange, SetTrueParameters

#: The reference's accuracy: error-controlled RK3, 100x tighter than the
#: default 1e-6 (near the barrier of the paper scenario its V agrees with
#: RK5 at 1e-12 to 2 % of the difference it measures).
REFERENCE_ACCURACY = 1e-8


@dataclasses.dataclass
class IntervalEnd:
    """Where the reference ended: its state and V at ``t``, the largest
    |e_i|/Δ_i per joint at its steps' ends, the steps it took, and whether it
    reached the time asked (False: its step budget or Drake stopped it)."""

    t: float
    q: np.ndarray
    v: np.ndarray
    theta_hat: np.ndarray
    V: float | None
    max_abs_e_over_delta: np.ndarray
    steps: int
    finished: bool


class IntervalSolver:
    """Solves ``loop`` again over [t0, t1] from a logged state (see the module
    docstring) with error-controlled RK3 at ``accuracy``, steps of at most
    ``max_step_size``; one call stops after ``max_steps`` steps.

    ``loop`` is a closed loop of the paper's controller (its θ̂ the only
    state besides the plant's), built without loggers; ``plant_changes`` the
    run's changes of the true arm.
    """

    def __init__(
        self,
        loop: ClosedLoop,
        plant_changes: Sequence[PlantChange] = (),
        accuracy: float = REFERENCE_ACCURACY,
        max_step_size: float = 1e-3,
        max_steps: int = 20_000,
    ):
        self.loop, self.accuracy = loop, accuracy
        self._changes = sorted(plant_changes, key=lambda change: change[0])
        self._max_steps = max_steps
        controller = loop.controller
        self._estimator = (
            controller.controller
            if isinstance(controller, FaultyController)
            else controller
        )
        self._noise = (
            controller.GetSubsystemByName("measurement_noise")
            if isinstance(controller, FaultyController)
            and controller.HasSubsystemNamed("measurement_noise")
            else None
        )
        self._simulator = Simulator(loop.diagram)
        settings = IntegratorSettings(
            accuracy=accuracy, max_step_size=max_step_size, max_steps=max_steps
        )
        ApplySimulatorConfig(settings.to_simulator_config(), self._simulator)
        self._simulator.set_monitor(self._monitor)
        self._bases: dict[int, object] = {}
        self._max = np.zeros(loop.plant.num_positions())
        self._steps, self._limit = 0, max_steps

    def _base(self, applied: int):
        """A default context with the first ``applied`` changes made."""
        if applied not in self._bases:
            context = self.loop.diagram.CreateDefaultContext()
            plant = self.loop.plant
            plant_context = plant.GetMyMutableContextFromRoot(context)
            for _, f in self._changes[:applied]:
                f(plant, plant_context)
            self._bases[applied] = context
        return self._bases[applied]

    def _monitor(self, root_context) -> EventStatus:
        e = self.loop.tracking_error(root_context)
        self._max = np.fmax(self._max, np.abs(e) / self.loop.Delta)
        self._steps += 1
        if self._steps < self._limit and np.all(np.isfinite(e)):
            return EventStatus.Succeeded()
        # Named after the diagram: a Python system here crashes pydrake.
        return EventStatus.ReachedTermination(self.loop.diagram, "reference stopped")

    def Solve(
        self,
        t0: float,
        t1: float,
        q: np.ndarray,
        v: np.ndarray,
        theta_hat: np.ndarray,
        max_steps: int | None = None,
    ) -> IntervalEnd:
        """The loop from (q, v, θ̂) at ``t0`` to ``t1`` (see the class), in at
        most ``max_steps`` steps (default: the class's)."""
        loop, plant = self.loop, self.loop.plant
        applied = sum(1 for t, _ in self._changes if t <= t0)
        root = self._simulator.get_mutable_context()
        root.SetTimeStateAndParametersFrom(self._base(applied))
        root.SetTime(t0)
        plant_context = plant.GetMyMutableContextFromRoot(root)
        plant.SetPositions(plant_context, q)
        plant.SetVelocities(plant_context, v)
        self._estimator.GetMyMutableContextFromRoot(root).SetContinuousState(theta_hat)
        if self._noise is not None:
            # The sample in force from t0 on (the one set at t0's event).
            period = self._noise.period
            self._noise.GetMyMutableContextFromRoot(root).SetDiscreteState(
                self._noise.Sample(math.floor(t0 / period + 1e-9))
            )
        SetTrueParameters(loop.diagram, plant_context)
        self._max = np.abs(loop.tracking_error(root)) / loop.Delta
        self._steps = 0
        self._limit = self._max_steps if max_steps is None else max_steps
        finished = True
        try:
            self._simulator.Initialize()
            for t, f in self._changes[applied:]:
                if t >= t1:
                    break
                self._simulator.AdvanceTo(t)
                f(plant, plant_context)
                SetTrueParameters(loop.diagram, plant_context)
            self._simulator.AdvanceTo(t1)
        except RuntimeError:
            finished = False
        t = root.get_time()
        finished = finished and t >= t1
        V = None
        if hasattr(loop.controller, "CalcLyapunovValue"):
            # Past Δ the barrier term is not defined: NaN there, quietly.
            with np.errstate(invalid="ignore", divide="ignore"):
                V = float(
                    loop.controller.CalcLyapunovValue(
                        loop.controller.GetMyContextFromRoot(root)
                    )
                )
        return IntervalEnd(
            t=t,
            q=plant.GetPositions(plant_context),
            v=plant.GetVelocities(plant_context),
            theta_hat=self._estimator.GetMyContextFromRoot(root)
            .get_continuous_state_vector()
            .CopyToVector(),
            V=V,
            max_abs_e_over_delta=self._max.copy(),
            steps=self._steps,
            finished=finished,
        )
