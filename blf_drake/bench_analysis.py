"""The bench's analysis case: what a run's analysis costs beyond simulating it.

Per arm, its scenario's tan design over the bench's horizon, timed side by
side (median of the repetitions, the cases alternating):

- ``state_only``: the closed loop logging only the plant's state and θ̂,
  simulated as :func:`blf_drake.simulation.Simulate` does (its integrator,
  its monitor of the barrier and of the step budget);
- the run with every analysis output, as ``python -m blf_drake run`` makes
  it: :func:`~blf_drake.scenario.simulate_design` (the loop logging what the
  analysis cannot recompute, then τ, e, r, Ke, V, V̇ computed from the logs,
  :mod:`blf_drake.batched_analysis`) and
  :func:`~blf_drake.scenario.report_design` (χ, −β‖x‖², the certified
  bound and the premises, :func:`blf_drake.analysis.theorem_check`);
- ``ports``: the same simulation logging the controller's analysis ports
  at every sample instead, the way runs did before (with the same report).

``ratio_to_state_only`` is the whole run's wall time (simulation, batched
analysis, report; building the loop is not counted) over ``state_only``'s.
The theorem check evaluates χ and β one sample at a time; the row also
gives their batched cost (:func:`blf_drake.batched_analysis.chi_ratios`,
:func:`~blf_drake.batched_analysis.betas`, equal to 1e-10) and
``ratio_to_state_only_batched_check``, the run's ratio with those in their
place: the part of the check that is not its own.
"""

from __future__ import annotations

import statistics
import time

import numpy as np
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator

from blf_drake import bounds
from blf_drake.batched_analysis import betas, chi_ratios
from blf_drake.batched_dynamics import BatchedInverseDynamics
from blf_drake.control_law import beta
from blf_drake.desired_regressor import sample_trajectory
from blf_drake.scenario import (
    PreparedScenario,
    build_loop,
    complete_analysis,
    report_design,
)
from blf_drake.scenario.run import analysis_logging
from blf_drake.simulation import Simulate, _BarrierMonitor

DESIGN = "tan"


def _simulate_state_only(prepared: PreparedScenario, duration: float) -> float:
    """Wall time of Initialize + AdvanceTo of the loop logging state and θ̂,
    set up as Simulate sets up a run (Simulate itself needs the desired
    state's log to build its result)."""
    loop = build_loop(
        prepared,
        DESIGN,
        desired_regressor=prepared.desired_regressor(duration),
        log_period=prepared.integrator.log_period,
        logged=("state", "estimated_parameters"),
    )
    simulator = Simulator(loop.diagram)
    ApplySimulatorConfig(prepared.integrator.to_simulator_config(), simulator)
    plant_context = loop.plant.GetMyMutableContextFromRoot(
        simulator.get_mutable_context()
    )
    loop.plant.SetPositions(plant_context, prepared.q0)
    loop.plant.SetVelocities(plant_context, prepared.v0)
    # The same monitor as Simulate's (the barrier, the step budget).
    simulator.set_monitor(
        _BarrierMonitor(loop, simulator, duration, prepared.integrator.max_steps)
    )
    start = time.perf_counter()
    simulator.Initialize()
    simulator.AdvanceTo(duration)
    return time.perf_counter() - start


def _simulate(prepared: PreparedScenario, duration: float, ports: bool):
    """(loop, result) of Simulate, the loop built as simulate_design builds
    it, or logging the analysis ports (``ports``); building is not timed."""
    table = prepared.desired_regressor(duration)
    loop = build_loop(
        prepared,
        DESIGN,
        desired_regressor=table,
        log_period=prepared.integrator.log_period,
        **({} if ports else analysis_logging(prepared, DESIGN, table)),
    )
    result = Simulate(
        loop,
        duration,
        prepared.q0,
        prepared.v0,
        prepared.integrator,
        plant_changes=prepared.true_arm.changes(),
        progress=False,
    )
    return loop, result


def _run_with_analysis(prepared: PreparedScenario, duration: float) -> dict:
    """The run with every analysis output, as simulate_design and
    report_design make it, its parts timed."""
    loop, result = _simulate(prepared, duration, ports=False)
    start = time.perf_counter()
    complete_analysis(prepared, loop, result)
    lyapunov = time.perf_counter() - start
    start = time.perf_counter()
    report_design(prepared, result)
    report = time.perf_counter() - start
    return {
        "result": result,
        "simulate": result.wall_time_s,
        "lyapunov": lyapunov,
        "report": report,
    }


def _check_parts(prepared: PreparedScenario, result) -> dict:
    """χ and β per sample (as the theorem check computes them) and batched."""
    gains = prepared.gains
    start = time.perf_counter()
    bounds.chi_ratio(
        prepared.plant, prepared.trajectory, gains, result.t, result.q, result.v
    )
    for _ in range(2):  # β for the premise, and again for −β‖x‖²
        np.array([beta(gains, Ke_t) for Ke_t in result.Ke])
    per_sample = time.perf_counter() - start
    start = time.perf_counter()
    qd_ddot = sample_trajectory(prepared.trajectory, result.t)[2]
    chi_ratios(
        BatchedInverseDynamics(prepared.plant),
        gains,
        result.q,
        result.v,
        result.qd,
        result.qd_dot,
        qd_ddot,
    )
    betas(gains, result.Ke)
    return {"per_sample": per_sample, "batched": time.perf_counter() - start}


def bench_analysis(
    scenarios: dict[str, PreparedScenario], duration: float, repetitions: int
) -> list[dict]:
    """One row per arm: the run with its analysis against ``state_only``."""
    rows = []
    for arm, prepared in scenarios.items():
        prepared.desired_regressor(duration)  # built once, outside the timings
        measured: dict[str, list[float]] = {
            key: [] for key in ("state_only", "simulate", "lyapunov", "report", "ports")
        }
        for _ in range(repetitions):
            measured["state_only"].append(_simulate_state_only(prepared, duration))
            timed = _run_with_analysis(prepared, duration)
            for key in ("simulate", "lyapunov", "report"):
                measured[key].append(timed[key])
            _, ports = _simulate(prepared, duration, ports=True)
            measured["ports"].append(ports.wall_time_s)
        result = timed["result"]
        check = _check_parts(prepared, result)
        wall = {key: statistics.median(values) for key, values in measured.items()}
        whole = wall["simulate"] + wall["lyapunov"] + wall["report"]
        batched_check = whole - check["per_sample"] + check["batched"]
        base = wall["state_only"]
        rows.append(
            {
                "arm": arm,
                "design": DESIGN,
                "scenario": prepared.scenario.name,
                "duration_s": duration,
                "samples": len(result.t),
                "repetitions": repetitions,
                "wall_s_state_only": base,
                "wall_s_simulate": wall["simulate"],
                "wall_s_lyapunov_batched": wall["lyapunov"],
                "wall_s_report": wall["report"],
                "wall_s_run": whole,
                "wall_s_simulate_logging_ports": wall["ports"],
                "wall_s_check_per_sample_chi_beta": check["per_sample"],
                "wall_s_check_batched_chi_beta": check["batched"],
                "ratio_to_state_only": whole / base,
                "ratio_to_state_only_batched_check": batched_check / base,
                "simulate_ratio_to_state_only": wall["simulate"] / base,
                "simulate_and_lyapunov_ratio_to_state_only": (
                    wall["simulate"] + wall["lyapunov"]
                )
                / base,
                "ports_ratio_to_state_only": (wall["ports"] + wall["report"]) / base,
            }
        )
    return rows
