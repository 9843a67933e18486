"""The bench's analysis case: what a run's analysis costs beyond simulating it.

Per arm, its scenario's tan design over the bench's horizon, timed side by
side in interleaved rounds (:mod:`blf_drake.bench.rounds`: a warm-up run of
each case, then the rounds; every ratio the median of the rounds' ratios,
with its spread):

- ``state_only``: the closed loop logging only the plant's state and θ̂,
  simulated as :func:`blf_drake.systems.simulation.Simulate` does (its integrator,
  its monitor of the barrier and of the step budget);
- ``run``: the run with every analysis output, as ``python -m blf_drake
  run`` makes it: :func:`~blf_drake.scenario.simulate_design` (the loop
  logging what the analysis cannot recompute, then τ, e, r, Ke, V, V̇
  computed from the logs, :mod:`blf_drake.analysis.batched`) and
  :func:`~blf_drake.scenario.report_design` (χ, −β‖x‖², the certified
  bound and the premises, :func:`blf_drake.analysis.metrics.theorem_check`);
- ``ports``: the same run logging the controller's analysis ports at every
  sample instead (``simulate_design(log_ports=True)``), with the same report.

``ratio_to_state_only`` is the whole run's wall time (simulation, analysis,
report; building the loop is not counted) over ``state_only``'s, per round.
"""

from __future__ import annotations

from collections.abc import Callable

from pydrake.systems.analysis import ApplySimulatorConfig, Simulator

from blf_drake.bench.rounds import (
    Stopwatch,
    cpu_share,
    headline_keys,
    interleave,
    median_of,
    ratio_keys,
    ratio_summary,
    rounds_record,
    summarize,
)
from blf_drake.scenario import PreparedScenario, build_loop, report_design
from blf_drake.scenario.run import design_loop, simulate_loop
from blf_drake.systems.barrier_monitor import BarrierMonitor

DESIGN = "tan"
CASES = ("state_only", "run", "ports")


def _simulate_state_only(prepared: PreparedScenario, duration: float) -> dict:
    """Wall and CPU time of Initialize + AdvanceTo of the loop logging state
    and θ̂, set up as Simulate sets up a run (Simulate itself needs the
    desired state's log to build its result)."""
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
    with Stopwatch() as clock:
        simulator.Initialize()
        simulator.AdvanceTo(duration)
    return {"wall_s": clock.wall_s, "cpu_s": clock.cpu_s}


def _run(prepared: PreparedScenario, duration: float, log_ports: bool) -> dict:
    """The run with every analysis output, as ``run`` makes it (building the
    loop not timed), its parts timed: the simulation (``Simulate``'s own
    timing), the analysis after it, the report; ``wall_s`` and ``cpu_s``
    the whole."""
    loop, duration = design_loop(prepared, DESIGN, duration, log_ports=log_ports)
    with Stopwatch() as simulated:
        result = simulate_loop(prepared, loop, duration)
    with Stopwatch() as reported:
        report_design(prepared, result)
    return {
        "samples": len(result.t),
        "simulate": result.wall_time_s,
        "analysis": simulated.wall_s - result.wall_time_s,
        "report": reported.wall_s,
        "wall_s": simulated.wall_s + reported.wall_s,
        "cpu_s": simulated.cpu_s + reported.cpu_s,
    }


def bench_analysis(
    scenarios: dict[str, PreparedScenario],
    duration: float,
    rounds: int | Callable[[float], int],
) -> list[dict]:
    """One row per arm: the run with its analysis against ``state_only``."""
    rows = []
    for arm, prepared in scenarios.items():
        prepared.desired_regressor(duration)  # built once, outside the timings
        cases = {
            "state_only": lambda p=prepared: _simulate_state_only(p, duration),
            "run": lambda p=prepared: _run(p, duration, log_ports=False),
            "ports": lambda p=prepared: _run(p, duration, log_ports=True),
        }
        entries = interleave(cases, rounds)
        row = {
            "arm": arm,
            "design": DESIGN,
            "scenario": prepared.scenario.name,
            "duration_s": duration,
            "samples": entries[-1]["results"]["run"]["samples"],
            "repetitions": len(entries),
        }
        row.update(_analysis_numbers(entries))
        rows.append(row)
    return rows


def _analysis_numbers(entries: list[dict]) -> dict:
    """Medians of the times, and of the rounds' ratios with their spread."""

    def part(key: str) -> list[float]:
        return [entry["results"]["run"][key] for entry in entries]

    base = [entry["wall_s"]["state_only"] for entry in entries]
    row = {
        "wall_s_state_only": median_of(entries, "state_only"),
        "wall_s_simulate": summarize(part("simulate"))["median"],
        "wall_s_lyapunov_batched": summarize(part("analysis"))["median"],
        "wall_s_report": summarize(part("report"))["median"],
        "wall_s_run": median_of(entries, "run"),
        "wall_s_run_logging_ports": median_of(entries, "ports"),
        **{f"cpu_s_{case}": median_of(entries, case, "cpu_s") for case in CASES},
    }
    row.update(headline_keys(entries, "ratio_to_state_only", "run", "state_only"))
    simulate = [s / b for s, b in zip(part("simulate"), base, strict=True)]
    row.update(ratio_keys("simulate_ratio_to_state_only", summarize(simulate)))
    row.update(
        ratio_keys(
            "ports_ratio_to_state_only", ratio_summary(entries, "ports", "state_only")
        )
    )
    row["cpu_share"] = cpu_share(entries)
    row["rounds"] = rounds_record(entries)
    for entry, record in zip(entries, row["rounds"], strict=True):
        record["parts_s"] = {
            key: entry["results"]["run"][key]
            for key in ("simulate", "analysis", "report")
        }
    return row
