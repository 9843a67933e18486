"""Running one design of a prepared scenario, and completing its analysis."""

import dataclasses
import math

import numpy as np
from pydrake.geometry import Meshcat

from blf_drake.analysis.batched import fill_lyapunov_series
from blf_drake.model.true_arm import segment_index
from blf_drake.scenario.budgets import check_budgets
from blf_drake.scenario.build import build_loop
from blf_drake.scenario.prepared import PreparedScenario
from blf_drake.scenario.schema import ScenarioError
from blf_drake.scenario.stiffness import check_steps
from blf_drake.systems.controller import ConstrainedAdaptiveController
from blf_drake.systems.diagram import ClosedLoop
from blf_drake.systems.faults import replay_lyapunov
from blf_drake.systems.simulation import LoopSimulator, SimulationResult
from blf_drake.systems.slotine_li import fill_slotine_li_analysis


def run_design(
    prepared: PreparedScenario,
    design: str,
    duration: float | None = None,
    *,
    meshcat: Meshcat | None = None,
) -> SimulationResult:
    """Simulates one design of the scenario (``duration`` overrides the file's).

    With ``meshcat`` the arm is drawn there as it moves (e.g. to record it).
    """
    return simulate_design(prepared, design, duration, meshcat=meshcat)[1]


def simulate_design(
    prepared: PreparedScenario,
    design: str,
    duration: float | None = None,
    *,
    meshcat: Meshcat | None = None,
    log_ports: bool = False,
) -> tuple[ClosedLoop, SimulationResult]:
    """As :func:`run_design`, returning the closed loop too (to look inside).

    ``log_ports``: log the controller's analysis ports at every sample and
    take the analysis from them, instead of computing it after the run
    from the state's log (:func:`analysis_logging`; the same values to
    1e-10, at more cost: the bench compares the two). Refuses
    (ScenarioError) a design the scenario does not have, and a
    ``duration`` past the scenario's budgets (:func:`check_budgets`), its
    predicted steps too (:func:`blf_drake.scenario.stiffness.check_steps`).
    """
    loop, duration = design_loop(
        prepared, design, duration, meshcat=meshcat, log_ports=log_ports
    )
    return loop, simulate_loop(prepared, loop, duration)


def design_loop(
    prepared: PreparedScenario,
    design: str,
    duration: float | None = None,
    *,
    meshcat: Meshcat | None = None,
    log_ports: bool = False,
) -> tuple[ClosedLoop, float]:
    """The checked closed loop of ``design`` and the duration to run it
    (the first half of :func:`simulate_design`)."""
    s = prepared.scenario
    if design not in prepared.design_names:
        raise ScenarioError(
            f"design '{design}' is not a design of the scenario (choose from "
            f"{', '.join(prepared.design_names)})"
        )
    if duration is None:
        duration = s.duration
    elif isinstance(duration, bool) or not (
        isinstance(duration, int | float) and math.isfinite(duration) and duration > 0
    ):
        raise ScenarioError(f"duration = {duration!r}: must be a number > 0")
    check_budgets(prepared, duration)
    check_steps(prepared, duration, [design])  # a stiff loop, before it runs
    # The table serves the paper's designs; the baselines have their own laws.
    table = prepared.desired_regressor(duration) if design in prepared.designs else None
    loop = build_loop(
        prepared,
        design,
        desired_regressor=table,
        meshcat=meshcat,
        log_period=prepared.integrator.log_period,
        **({} if log_ports else analysis_logging(prepared, design, table)),
    )
    return loop, duration


def simulate_loop(
    prepared: PreparedScenario, loop: ClosedLoop, duration: float
) -> SimulationResult:
    """Simulates a loop of :func:`design_loop` and completes its analysis
    (the second half of :func:`simulate_design`)."""
    simulator = ScenarioSimulator(prepared, loop, duration)
    simulator.AdvanceTo(duration)
    return simulator.result()


class ScenarioSimulator:
    """One design of a prepared scenario in Drake's Simulator, set up as
    :func:`run_design` sets it up (the scenario's integrator settings, its
    initial state, the true arm and its changes, the barrier monitor), for
    you to advance: made by :func:`MakeSimulator`.

    :meth:`AdvanceTo` as often as you like, up to ``duration``; then
    :meth:`result` is the :class:`SimulationResult` ``run_design`` would
    have returned: bit for bit when advanced to ``duration`` in one call
    (the true arm's changes are stops of its own either way); each further
    stop ends an integrator step there, as Drake's ``AdvanceTo`` does, so
    the steps and the last digits differ. ``loop`` is the
    closed loop (``loop.diagram``, ``loop.plant``, ``loop.controller``),
    ``simulator`` Drake's Simulator (read its context; advance through this
    object, which applies the true arm's changes and turns a barrier
    crossing into a status).
    """

    def __init__(self, prepared: PreparedScenario, loop: ClosedLoop, duration: float):
        self.prepared, self.loop, self.duration = prepared, loop, duration
        self._changes = prepared.true_arm.changes()
        self._run = LoopSimulator(
            loop,
            prepared.q0,
            prepared.v0,
            prepared.integrator,
            plant_changes=self._changes,
            duration=duration,
        )
        self.simulator = self._run.simulator
        self._result: SimulationResult | None = None

    def AdvanceTo(self, t: float) -> None:
        """Advances to ``t`` ≤ ``duration`` (nothing once the run stopped)."""
        if not t <= self.duration:
            raise ValueError(
                f"t = {t}: past the duration {self.duration:g} s this simulator "
                "was made for (its Yd table covers no more); make one with "
                "MakeSimulator(prepared, design, duration)"
            )
        self._result = None
        self._run.AdvanceTo(t)

    @property
    def stopped(self) -> bool:
        """Whether the run was stopped (a barrier crossed, a failure, the budget)."""
        return self._run.stopped

    def result(self) -> SimulationResult:
        """The run so far, its analysis completed as ``run_design`` does."""
        if self._result is None:
            result = self._run.result()
            note = _fixed_step_note(
                self.prepared, result, self.duration, len(self._changes)
            )
            result.message = "; ".join(m for m in (result.message, note) if m)
            complete_analysis(self.prepared, self.loop, result)
            self._result = result
        return self._result


def MakeSimulator(
    prepared: PreparedScenario,
    design: str,
    duration: float | None = None,
    *,
    meshcat: Meshcat | None = None,
    log_ports: bool = False,
) -> ScenarioSimulator:
    """A :class:`ScenarioSimulator` of ``design``, for up to ``duration``
    (default: the scenario's): your own ``AdvanceTo``, then ``result()``,
    gives what :func:`run_design` gives. Refuses (ScenarioError) what
    :func:`simulate_design` refuses."""
    loop, duration = design_loop(
        prepared, design, duration, meshcat=meshcat, log_ports=log_ports
    )
    return ScenarioSimulator(prepared, loop, duration)


def analysis_logging(prepared: PreparedScenario, design: str, table) -> dict:
    """What the loop of ``design`` logs (``build_loop`` keywords): for the
    paper's continuous controller on the true state (no sampling, no
    faults), not its analysis ports but what the analysis needs to follow
    from the logs, and τ only where Yd is computed online (``table`` None:
    replaying the law would cost more than logging it); otherwise the
    defaults (everything, the analysis ports included)."""
    if not (
        design in prepared.designs
        and prepared.sample_period <= 0
        and not prepared.faults.active
    ):
        return {}
    logged = ["state", "desired_state", "estimated_parameters"]
    if table is None:
        logged.append("generalized_force")
    return {"logged": logged}


def _fixed_step_note(
    prepared: PreparedScenario,
    result: SimulationResult,
    duration: float,
    num_changes: int,
) -> str:
    """Why a fixed-step run took more steps than duration / step, if it did.

    Drake's simulator ends a step at every event: the log is at a multiple
    of the step (IntegratorSettings.log_period), but noise and controller
    samples and changes of the true arm keep their own times.
    """
    integrator = prepared.integrator
    if not integrator.fixed_step or result.status == "failed":
        return ""
    h = integrator.max_step_size
    expected = math.ceil(duration / h - 1e-9)
    if result.steps <= expected + num_changes + 1:
        return ""
    causes = []
    if prepared.faults.noisy:
        causes.append(f"a noise sample every {prepared.faults.noise_period:g} s")
    if prepared.sample_period > 0:
        causes.append(f"a controller sample every {prepared.sample_period:g} s")
    if num_changes:
        causes.append("the changes of the true arm")
    return (
        f"the fixed step {h:g} s was cut to {result.steps} steps, not {expected}: "
        "Drake ends a step at every event ("
        + (", ".join(causes) or "events of the diagram")
        + ")"
    )


def complete_analysis(
    prepared: PreparedScenario, loop: ClosedLoop, result: SimulationResult
) -> None:
    """Fills in V and V̇ of a run where the loop's loggers could not.

    Slotine–Li's analysis ports are not logged by ConnectClosedLoop, and
    under faults the paper controller's own V̇ is at its measured state: V
    and V̇ are then evaluated from the logs, along the true state with the
    applied τ (:func:`blf_drake.systems.slotine_li.fill_slotine_li_analysis`,
    :func:`faults.replay_lyapunov`). A run of the paper's continuous
    controller that did not log its analysis ports (:func:`simulate_design`
    does not) gets e, r, Ke, V and V̇ from its logs, batched
    (:func:`blf_drake.analysis.batched.fill_lyapunov_series`).
    """
    if not loop.loggers:
        return
    if result.design == "slotine_li":
        replay, controller = fill_slotine_li_analysis, loop.controller
    elif result.design in prepared.designs and prepared.faults.active:
        replay, controller = replay_lyapunov, loop.controller.controller
    elif (
        result.design in prepared.designs
        and result.V is None
        and isinstance(loop.controller, ConstrainedAdaptiveController)
    ):
        replay, controller = fill_lyapunov_series, loop.controller
    else:
        return
    if not result.plant_changes:  # one true arm over the run: the controller's
        replay(controller, result, prepared.trajectory)
        return
    # The arm changed during the run: replay each segment with the true
    # parameters in force there (the sample at a change is the one before).
    segments = prepared.true_segments()
    index = segment_index(result.t, segments)
    pieces = []
    for k, (_, context) in enumerate(segments):
        rows = np.flatnonzero(index == k)
        if rows.size == 0:
            continue
        logged = ("t", "q", "v", "qd", "qd_dot", "tau", "theta_hat", "e", "r", "Ke")
        piece = dataclasses.replace(
            result,
            **{
                name: getattr(result, name)[rows]
                for name in logged
                if getattr(result, name) is not None
            },
            **{name: None for name in ("V", "Vdot")},
        )
        if replay is fill_slotine_li_analysis:
            piece.e = piece.r = None
        if replay is fill_lyapunov_series:
            piece.e = piece.r = piece.Ke = None
        controller.SetTrueParameters(context)
        replay(controller, piece, prepared.trajectory)
        pieces.append(piece)
    for name in ("tau", "e", "r", "Ke", "V", "Vdot"):
        if getattr(pieces[0], name) is not None:
            setattr(result, name, np.concatenate([getattr(p, name) for p in pieces]))
    controller.SetTrueParameters(segments[-1][1])
