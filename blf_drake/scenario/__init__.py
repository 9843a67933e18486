"""Scenarios: a scenario file in, checked runs and their reports out.

:func:`prepare` (:mod:`.check`) checks every value of a scenario (loaded by
:mod:`blf_drake.config`) before anything runs and builds its objects;
:func:`build_loop` (:mod:`.build`) turns it into one design's closed-loop
Diagram; :func:`run_design` (:mod:`.run`) simulates it and
:func:`report_design` (:mod:`.report`) gives its JSON report. The loading
API of :mod:`blf_drake.config` is importable from here too, as the one
entry point a user needs.
"""

from blf_drake.config import (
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
    find_scenario,
    load_scenario,
    parse_scenario,
    shipped_scenarios,
)
from blf_drake.scenario.build import build_loop
from blf_drake.scenario.check import prepare
from blf_drake.scenario.parts import nominal_model_scale
from blf_drake.scenario.prepared import PreparedScenario
from blf_drake.scenario.report import report_design
from blf_drake.scenario.run import complete_analysis, run_design, simulate_design

__all__ = [
    "ControllerConfig",
    "DesignConfig",
    "FaultsConfig",
    "InitialStateConfig",
    "PayloadConfig",
    "PreparedScenario",
    "Scenario",
    "ScenarioError",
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
