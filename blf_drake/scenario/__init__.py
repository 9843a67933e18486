"""Scenarios: a scenario file in, checked runs and their reports out.

A scenario is YAML loaded into the dataclasses of :mod:`.schema` (a
contract) with Drake's ``yaml_load_typed`` (:mod:`.loading`: UTF-8 only,
YAML errors with line and column, no key given twice; :mod:`.shape`: keys,
shapes and types). :func:`prepare` (:mod:`.check`, with :mod:`.parts`,
:mod:`.physical`, :mod:`.budgets`, :mod:`.values`) checks every value
against the arm before anything runs and builds its objects
(:mod:`.prepared`); :func:`build_loop` (:mod:`.build`, the composition
root) turns it into one design's closed-loop Diagram; :func:`run_design`
(:mod:`.run`) simulates it, its steps predicted first (:mod:`.stiffness`,
on the loop linearized along the trajectory, :mod:`.loop_rates`), and
:func:`report_design` (:mod:`.report`) gives its JSON report. Errors are
:class:`ScenarioError`, naming the field and its value.

Uses: :mod:`blf_drake.analysis`, :mod:`blf_drake.systems`,
:mod:`blf_drake.model`, :mod:`blf_drake.law`.
"""

from blf_drake.scenario.build import build_loop
from blf_drake.scenario.check import prepare
from blf_drake.scenario.loading import (
    find_scenario,
    load_scenario,
    parse_scenario,
    shipped_scenarios,
)
from blf_drake.scenario.parts import nominal_model_scale
from blf_drake.scenario.prepared import PreparedScenario
from blf_drake.scenario.report import report_design
from blf_drake.scenario.run import (
    MakeSimulator,
    ScenarioSimulator,
    complete_analysis,
    run_design,
    simulate_design,
)
from blf_drake.scenario.schema import (
    ControllerConfig,
    DesignConfig,
    FaultsConfig,
    InitialStateConfig,
    PayloadConfig,
    Scenario,
    ScenarioError,
    SimulatorSettingsConfig,
    SweepConfig,
    TrajectoryConfig,
)

__all__ = [
    "ControllerConfig",
    "DesignConfig",
    "FaultsConfig",
    "InitialStateConfig",
    "MakeSimulator",
    "PayloadConfig",
    "PreparedScenario",
    "Scenario",
    "ScenarioError",
    "ScenarioSimulator",
    "SimulatorSettingsConfig",
    "SweepConfig",
    "TrajectoryConfig",
    "build_loop",
    "complete_analysis",
    "find_scenario",
    "load_scenario",
    "nominal_model_scale",
    "parse_scenario",
    "prepare",
    "report_design",
    "run_design",
    "shipped_scenarios",
    "simulate_design",
]
