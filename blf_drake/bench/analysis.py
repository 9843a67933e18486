"""The bench's analysis case: what a run's analysis costs beyond simulating it.

Per arm, its scenario's tan design over the bench's horizon, timed side by
side in interleaved rounds, each round's runs cut in slices taken in turn
(:mod:`blf_drake.bench.slices`: a warm-up run of each case, then the
rounds; every ratio the median of the rounds' ratios, with its spread):

- ``state_only``: the closed loop logging only the plant's state and θ̂,
  simulated as :func:`blf_drake.systems.simulation.Simulate` does
  (:class:`~blf_drake.systems.simulation.LoopSimulator`: its integrator,
  the true arm's changes, its monitor of the barrier and of the step
  budget), its logs copied out as arrays;
- ``run``: the run with every analysis output, as ``python -m blf_drake
  run`` makes it (:class:`~blf_drake.scenario.ScenarioSimulator`): the
  loop logging what the analysis cannot recompute, simulated; then, after
  the last slice, τ, e, r, Ke, V, V̇ computed from the logs
  (``result()``, :mod:`blf_drake.analysis.batched`) and
  :func:`~blf_drake.scenario.report_design` (χ, −β‖x‖², the certified
  bound and the premises, :func:`blf_drake.analysis.metrics.theorem_check`);
- ``ports``: the same run logging the controller's analysis ports at every
  sample instead (``log_ports=True``), with the same report.

``ratio_to_state_only`` is the whole run's wall time (simulation, analysis,
report; building the loop and its Simulator is not counted, for either)
over ``state_only``'s, per round.
"""

from __future__ import annotations

from collections.abc import Callable

from blf_drake.bench.rounds import (
    Stopwatch,
    cpu_share,
    headline_keys,
    median_of,
    ratio_keys,
    ratio_summary,
    rounds_record,
    summarize,
)
from blf_drake.bench.slices import SLICES, interleave_slices, slice_boundaries
from blf_drake.scenario import (
    PreparedScenario,
    ScenarioSimulator,
    build_loop,
    report_design,
)
from blf_drake.scenario.run import design_loop
from blf_drake.systems.simulation import LoopSimulator

DESIGN = "tan"
CASES = ("state_only", "run", "ports")


class _StateOnly:
    """The loop logging state and θ̂, set up as Simulate sets up a run, in
    slices; ``finish`` copies its logs out as arrays, as Simulate's result
    holds them (Simulate itself needs the desired state's log)."""

    def __init__(self, prepared: PreparedScenario, boundaries: list[float]):
        loop = build_loop(
            prepared,
            DESIGN,
            desired_regressor=prepared.desired_regressor(boundaries[-1]),
            log_period=prepared.integrator.log_period,
            logged=("state", "estimated_parameters"),
        )
        self.boundaries = boundaries
        self.simulator = LoopSimulator(
            loop,
            prepared.q0,
            prepared.v0,
            prepared.integrator,
            plant_changes=prepared.true_arm.changes(),
            progress=False,
            duration=boundaries[-1],
        )

    def advance(self, k: int) -> None:
        self.simulator.AdvanceTo(self.boundaries[k])

    def finish(self) -> dict:
        root = self.simulator.simulator.get_context()
        logs = [sink.FindLog(root) for sink in self.simulator.loop.loggers.values()]
        arrays = [(log.sample_times().copy(), log.data().copy()) for log in logs]
        return {"samples": len(arrays[0][0])}


class _Run:
    """The run with every analysis output, as ``run`` makes it, in slices;
    ``finish`` completes its analysis (timed apart: ``analysis_wall_s``) and
    its report."""

    def __init__(
        self, prepared: PreparedScenario, boundaries: list[float], log_ports: bool
    ):
        loop, duration = design_loop(
            prepared, DESIGN, boundaries[-1], log_ports=log_ports
        )
        self.prepared, self.boundaries = prepared, boundaries
        self.simulator = ScenarioSimulator(prepared, loop, duration)

    def advance(self, k: int) -> None:
        self.simulator.AdvanceTo(self.boundaries[k])

    def finish(self) -> dict:
        with Stopwatch() as analysed:
            result = self.simulator.result()
        report_design(self.prepared, result)
        return {
            "status": result.status,
            "samples": len(result.t),
            "analysis_wall_s": analysed.wall_s,
        }


def _sliced(make: Callable[[list[float]], object], duration: float):
    """A case of :func:`~blf_drake.bench.slices.interleave_slices`: ``make``
    of the slice boundaries."""
    return lambda slices: make(slice_boundaries(duration, slices))


def bench_analysis(
    scenarios: dict[str, PreparedScenario],
    duration: float,
    rounds: int | Callable[[float], int],
    slices: int = SLICES,
) -> list[dict]:
    """One row per arm: the run with its analysis against ``state_only``."""
    rows = []
    count = len(slice_boundaries(duration, slices))
    for arm, prepared in scenarios.items():
        prepared.desired_regressor(duration)  # built once, outside the timings
        cases = {
            "state_only": _sliced(lambda b, p=prepared: _StateOnly(p, b), duration),
            "run": _sliced(lambda b, p=prepared: _Run(p, b, False), duration),
            "ports": _sliced(lambda b, p=prepared: _Run(p, b, True), duration),
        }
        entries, _ = interleave_slices(cases, rounds, count)
        row = {
            "arm": arm,
            "design": DESIGN,
            "scenario": prepared.scenario.name,
            "duration_s": duration,
            "samples": entries[-1]["results"]["run"]["samples"],
            "repetitions": len(entries),
            "slices": count,
            "status": entries[-1]["results"]["run"]["status"],
        }
        row.update(_analysis_numbers(entries))
        rows.append(row)
    return rows


def _analysis_numbers(entries: list[dict]) -> dict:
    """Medians of the times, and of the rounds' ratios with their spread."""

    def parts(result: dict) -> dict[str, float]:
        # simulate + analysis + report = the run's wall time.
        analysis = result["analysis_wall_s"]
        return {
            "simulate": result["advance_wall_s"],
            "analysis": analysis,
            "report": result["finish_wall_s"] - analysis,
        }

    split = [parts(entry["results"]["run"]) for entry in entries]

    def part(key: str) -> list[float]:
        return [each[key] for each in split]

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
    for each, record in zip(split, row["rounds"], strict=True):
        record["parts_s"] = each
    return row
