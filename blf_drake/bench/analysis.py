"""The bench's analysis case: what a run's analysis costs beyond simulating it.

Per arm, its scenario's tan design over the bench's horizon, timed side by
side (median of the repetitions, the cases alternating):

- ``state_only``: the closed loop logging only the plant's state and θ̂,
  simulated as :func:`blf_drake.systems.simulation.Simulate` does (its integrator,
  its monitor of the barrier and of the step budget);
- the run with every analysis output, as ``python -m blf_drake run`` makes
  it: :func:`~blf_drake.scenario.simulate_design` (the loop logging what the
  analysis cannot recompute, then τ, e, r, Ke, V, V̇ computed from the logs,
  :mod:`blf_drake.analysis.batched`) and
  :func:`~blf_drake.scenario.report_design` (χ, −β‖x‖², the certified
  bound and the premises, :func:`blf_drake.analysis.metrics.theorem_check`);
- ``ports``: the same run logging the controller's analysis ports at every
  sample instead (``simulate_design(log_ports=True)``), with the same report.

``ratio_to_state_only`` is the whole run's wall time (simulation, analysis,
report; building the loop is not counted) over ``state_only``'s.
"""

from __future__ import annotations

import statistics
import time

from pydrake.systems.analysis import ApplySimulatorConfig, Simulator

from blf_drake.scenario import PreparedScenario, build_loop, report_design
from blf_drake.scenario.run import design_loop, simulate_loop
from blf_drake.systems.barrier_monitor import BarrierMonitor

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
        BarrierMonitor(loop, simulator, duration, prepared.integrator.max_steps)
    )
    start = time.perf_counter()
    simulator.Initialize()
    simulator.AdvanceTo(duration)
    return time.perf_counter() - start


def _run(prepared: PreparedScenario, duration: float, log_ports: bool) -> dict:
    """The run with every analysis output, as ``run`` makes it (building the
    loop not timed), its parts timed: the simulation (``Simulate``'s own
    timing), the analysis after it, the report."""
    loop, duration = design_loop(prepared, DESIGN, duration, log_ports=log_ports)
    start = time.perf_counter()
    result = simulate_loop(prepared, loop, duration)
    total = time.perf_counter() - start
    start = time.perf_counter()
    report_design(prepared, result)
    return {
        "result": result,
        "simulate": result.wall_time_s,
        "analysis": total - result.wall_time_s,
        "report": time.perf_counter() - start,
    }


def bench_analysis(
    scenarios: dict[str, PreparedScenario], duration: float, repetitions: int
) -> list[dict]:
    """One row per arm: the run with its analysis against ``state_only``."""
    rows = []
    for arm, prepared in scenarios.items():
        prepared.desired_regressor(duration)  # built once, outside the timings
        measured: dict[str, list[float]] = {
            key: []
            for key in ("state_only", "simulate", "analysis", "report", "ports")
        }
        for _ in range(repetitions):
            measured["state_only"].append(_simulate_state_only(prepared, duration))
            timed = _run(prepared, duration, log_ports=False)
            for key in ("simulate", "analysis", "report"):
                measured[key].append(timed[key])
            ports = _run(prepared, duration, log_ports=True)
            measured["ports"].append(
                ports["simulate"] + ports["analysis"] + ports["report"]
            )
        samples = len(timed["result"].t)
        wall = {key: statistics.median(values) for key, values in measured.items()}
        whole = wall["simulate"] + wall["analysis"] + wall["report"]
        base = wall["state_only"]
        rows.append(
            {
                "arm": arm,
                "design": DESIGN,
                "scenario": prepared.scenario.name,
                "duration_s": duration,
                "samples": samples,
                "repetitions": repetitions,
                "wall_s_state_only": base,
                "wall_s_simulate": wall["simulate"],
                "wall_s_lyapunov_batched": wall["analysis"],
                "wall_s_report": wall["report"],
                "wall_s_run": whole,
                "wall_s_run_logging_ports": wall["ports"],
                "ratio_to_state_only": whole / base,
                "simulate_ratio_to_state_only": wall["simulate"] / base,
                "ports_ratio_to_state_only": wall["ports"] / base,
            }
        )
    return rows
