"""Running one design of a prepared scenario, and completing its analysis."""

import dataclasses

import numpy as np
from pydrake.geometry import Meshcat

from blf_drake.diagram import (
    ClosedLoop,
)
from blf_drake.faults import (
    replay_lyapunov,
    segment_index,
)
from blf_drake.scenario.build import build_loop
from blf_drake.scenario.prepared import PreparedScenario
from blf_drake.simulation import Simulate, SimulationResult
from blf_drake.slotine_li import fill_slotine_li_analysis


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
) -> tuple[ClosedLoop, SimulationResult]:
    """As :func:`run_design`, returning the closed loop too (to look inside)."""
    s = prepared.scenario
    duration = s.duration if duration is None else duration
    # The table serves the paper's designs; the baselines have their own laws.
    table = prepared.desired_regressor(duration) if design in prepared.designs else None
    loop = build_loop(prepared, design, desired_regressor=table, meshcat=meshcat)
    result = Simulate(
        loop,
        duration,
        prepared.q0,
        prepared.v0,
        prepared.integrator,
        plant_changes=prepared.true_arm.changes(),
    )
    complete_analysis(prepared, loop, result)
    return loop, result


def complete_analysis(
    prepared: PreparedScenario, loop: ClosedLoop, result: SimulationResult
) -> None:
    """Fills in V and V̇ of a run where the loop's loggers could not.

    Slotine–Li's analysis ports are not logged by ConnectClosedLoop, and
    under faults the paper controller's own V̇ is at its measured state: V
    and V̇ are then evaluated from the logs, along the true state with the
    applied τ (:func:`blf_drake.slotine_li.fill_slotine_li_analysis`,
    :func:`faults.replay_lyapunov`).
    """
    if not loop.loggers:
        return
    if result.design == "slotine_li":
        replay, controller = fill_slotine_li_analysis, loop.controller
    elif result.design in prepared.designs and prepared.faults.active:
        replay, controller = replay_lyapunov, loop.controller.controller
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
        piece = dataclasses.replace(
            result,
            **{
                name: getattr(result, name)[rows]
                for name in ("t", "q", "v", "qd", "qd_dot", "tau", "theta_hat")
            },
            **{name: None for name in ("V", "Vdot")},
        )
        if replay is fill_slotine_li_analysis:
            piece.e = piece.r = None
        controller.SetTrueParameters(context)
        replay(controller, piece, prepared.trajectory)
        pieces.append(piece)
    for name in ("e", "r", "V", "Vdot"):
        if getattr(pieces[0], name) is not None:
            setattr(result, name, np.concatenate([getattr(p, name) for p in pieces]))
    controller.SetTrueParameters(segments[-1][1])
