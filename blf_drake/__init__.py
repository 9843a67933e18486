"""blf_drake: barrier-Lyapunov position-constrained adaptive control on Drake.

The controller of Gul, Zergeroglu, Tatlicioglu and Kilinc, "Desired Model
Compensation based Position Constrained Control of Robotic Manipulators":
a desired-compensation adaptive law whose tracking-error gain Ke(e) comes
from a barrier Lyapunov function, so that every joint error stays inside a
user-chosen bound |e_i(t)| < Δ_i while converging to zero.

Three ways in:

1. The command line, on a shipped scenario or a YAML file of your own
   (``--help`` lists the scenarios, the options and the exit status)::

       python -m blf_drake run paper --json results/paper.json --plots results

2. A scenario from Python::

       from blf_drake import load_scenario, prepare, report_design, run_design

       prepared = prepare(load_scenario("paper"))  # or the path of a YAML file
       result = run_design(prepared, "tan")  # a SimulationResult
       print(report_design(prepared, result)["max_abs_e_over_delta"])

   With an ``uncertainty:`` section, ``certify_scenario(prepared)`` gives
   each design's bound on |e_i| before any run (``python -m blf_drake
   certify``). ``simulation_run_log(prepared, "tan", result)`` is the run
   as a :class:`RunLog`, and ``identify([log], prepared.plant)`` identifies
   the arm from logs (``python -m blf_drake identify``).

3. Your own diagram::

       from blf_drake import ControlGains, MakeClosedLoop, Simulate, SineRamp
       from blf_drake import TanBarrier

       gains = ControlGains(alpha=[2, 2], Kr=[1, 1], Gamma=[5, 1, 1, 5, 1],
                            kn=0.25, rho1=(6, 0), rho2=(6, 0))
       loop = MakeClosedLoop("two_link_direct_drive", SineRamp([0.7, 1.2], 1.0, 0.3),
                             TanBarrier(k=[1, 1], Delta=[0.1, 0.1]), gains,
                             regressor="paper")
       result = Simulate(loop, 20.0, q0=[0.05, -0.05], v0=[0, 0])

   ``loop.diagram`` is an ordinary Drake Diagram; ``loop.controller`` (a
   :class:`ConstrainedAdaptiveController`) has Drake's port names
   (``estimated_state``, ``desired_state``, ``desired_acceleration`` in,
   ``generalized_force`` out) and analysis outputs.

The names below are imported on first use, so ``import blf_drake`` itself
loads neither Drake nor matplotlib.
"""

from __future__ import annotations

import importlib

__version__ = "0.1.0"

#: Each public name and the module that holds it.
_HOMES = {
    # a scenario in, runs and reports out
    "load_scenario": "blf_drake.scenario",
    "parse_scenario": "blf_drake.scenario",
    "shipped_scenarios": "blf_drake.scenario",
    "prepare": "blf_drake.scenario",
    "build_loop": "blf_drake.scenario",
    "run_design": "blf_drake.scenario",
    "MakeSimulator": "blf_drake.scenario",
    "ScenarioSimulator": "blf_drake.scenario",
    "report_design": "blf_drake.scenario",
    "certify_scenario": "blf_drake.scenario.uncertainty",
    "predict_steps": "blf_drake.scenario.stiffness",
    "simulation_run_log": "blf_drake.scenario.run_logs",
    # identification from run logs
    "RunLog": "blf_drake.model.run_log",
    "load_run_log": "blf_drake.model.run_log",
    "identify": "blf_drake.identification.identify",
    "IdentificationSettings": "blf_drake.identification.identify",
    "DesignConfig": "blf_drake.scenario",
    "PreparedScenario": "blf_drake.scenario",
    "Scenario": "blf_drake.scenario",
    "ScenarioError": "blf_drake.scenario",
    # your own diagram
    "ArmSource": "blf_drake.model.arms",
    "ConstantGain": "blf_drake.law.barriers",
    "LogBarrier": "blf_drake.law.barriers",
    "TanBarrier": "blf_drake.law.barriers",
    "ControlGains": "blf_drake.law.control_law",
    "ConstrainedAdaptiveController": "blf_drake.systems.controller",
    "MakeClosedLoop": "blf_drake.systems.diagram",
    "MakeRegressor": "blf_drake.systems.diagram",
    "JointTorqueRegressor": "blf_drake.model.regressor",
    "TwoLinkPaperRegressor": "blf_drake.model.paper_regressor",
    "Simulate": "blf_drake.systems.simulation",
    "LoopSimulator": "blf_drake.systems.simulation",
    "BarrierMonitor": "blf_drake.systems.barrier_monitor",
    "SetTrueParameters": "blf_drake.systems.simulation",
    "SimulationResult": "blf_drake.systems.simulation",
    "SineRamp": "blf_drake.model.trajectories",
    # outputs
    "format_table": "blf_drake.outputs.tables",
    "record_html": "blf_drake.outputs.animation",
    "record_run": "blf_drake.outputs.animation",
}

__all__ = ["__version__", *_HOMES]


def __getattr__(name: str):
    # PEP 562: the home module is imported at the first use of one of its
    # names (Drake takes a second to load; a plain import should not).
    home = _HOMES.get(name)
    if home is None:
        raise AttributeError(f"module 'blf_drake' has no attribute '{name}'")
    value = getattr(importlib.import_module(home), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted({*globals(), *_HOMES})
