"""``python -m blf_drake check SCENARIO [--duration S] [--max-steps N]``:
everything ``run`` checks before it simulates, and what follows from the
scenario without simulating, printed; nothing is run.

It prints the checks the scenario passed (:func:`blf_drake.scenario.prepare`),
the steps each design's run is predicted to take against the budget
(:mod:`blf_drake.scenario.stiffness`), and per barrier design V(0) over
the initial states the runs start from, the bound on |e_i| it certifies
and β (:mod:`blf_drake.design.assess`, the designer's), with an
``uncertainty:`` section also the a-priori bound over that set
(:func:`blf_drake.scenario.uncertainty.certify_scenario`). Exit 0; a
scenario ``run`` would refuse (bad input, a run predicted past its step
budget) is one line and exit 2, as there.
"""

from __future__ import annotations

import argparse
import dataclasses

import numpy as np

from blf_drake.design.assess import initial_lyapunov
from blf_drake.design.report import certified_text
from blf_drake.law.control_law import beta
from blf_drake.scenario import ScenarioError, load_scenario, prepare
from blf_drake.scenario.stiffness import check_steps, loop_samples
from blf_drake.scenario.uncertainty import certify_scenario


def add_check_parser(commands, common: dict, scenario_help: str) -> None:
    """The ``check`` subcommand's arguments."""
    parser = commands.add_parser(
        "check",
        help="check a scenario and report what follows from it, nothing simulated",
        description=(
            "Checks a scenario as run does before it simulates and prints the "
            "checks passed, the steps each design's run is predicted to take "
            "against simulator.max_steps, and per barrier design V(0), the "
            "bound on |e_i| it certifies and beta (with an uncertainty: "
            "section, the a-priori bound over that set too). Nothing is "
            "simulated; a scenario run would refuse exits 2 with its one line."
        ),
        **common,
    )
    parser.add_argument("scenario", help=scenario_help)
    parser.add_argument(
        "--duration",
        type=float,
        metavar="S",
        help="check a run this long [s] (default: the scenario's duration)",
    )
    parser.add_argument(
        "--max-steps",
        type=int,
        metavar="N",
        help="the step budget of each run (default: the scenario's "
        "simulator.max_steps)",
    )


def check_command(args: argparse.Namespace) -> int:
    """Prints the report (module docstring); returns 0. Raises ScenarioError
    for what ``run`` refuses."""
    scenario = load_scenario(args.scenario)
    if args.duration is not None:
        if not args.duration > 0:
            raise ScenarioError(f"--duration = {args.duration}: must be > 0")
        scenario.duration = args.duration
    if args.max_steps is not None:
        if args.max_steps < 1:
            raise ScenarioError(f"--max-steps = {args.max_steps}: must be >= 1")
        scenario.simulator.max_steps = args.max_steps
    prepared = prepare(scenario)
    predictions = check_steps(prepared)
    s, n = prepared.scenario, len(prepared.Delta)
    print(
        f"scenario {s.name}: arm {s.arm_source().describe()} ({n} joints), "
        f"regressor {s.regressor} ({len(prepared.gains.Gamma)} parameters), "
        f"{s.duration:g} s, designs {', '.join(prepared.design_names)}"
    )
    print(
        "checks passed: every value's type and range; the arm (M(q) positive "
        "definite, its drives); the trajectory inside the joints' position and "
        f"velocity limits over the {s.duration:g} s; Δ inside each joint's travel; "
        "|e_i(0)| < Δ_i; the integrator's accuracy against min Δ; the log "
        "and step budgets"
    )
    if prepared.rho_estimate is not None:
        rho = prepared.rho_estimate
        print(
            f"rho: auto -> rho1 = {rho.rho1:.4g}, rho2 = {rho.rho2:.4g} (worst "
            f"sampled ratio {rho.worst_ratio:.3g})"
        )
    integrator = prepared.integrator
    print(
        f"steps predicted ({integrator.scheme}, simulator.max_steps = "
        f"{integrator.max_steps}; nothing simulated):"
    )
    # Designs predicted alike (the same Ke(0), the baselines) share a line.
    alike: dict[str, list[str]] = {}
    for prediction in predictions:
        text = prediction.summary()[len(prediction.design) + 2 :]
        if prediction.warned:
            text = prediction.warning()[len(prediction.design) + 2 :]
            text = f"{text} (warning)"
        alike.setdefault(text, []).append(prediction.design)
    for text, names in alike.items():
        print(f"  {', '.join(names)}: {text}")
    for line in _lyapunov_lines(prepared):
        print(line)
    return 0


def _lyapunov_lines(prepared) -> list[str]:
    """Per barrier design V(0) and its certified bound, at the file's initial
    state (what ``run`` reports as V_initial) and over a sweep's draws, and
    β; the a-priori bound over the ``uncertainty:`` set."""
    barriers = {n: d for n, d in prepared.designs.items() if d.constrains_error}
    samples = loop_samples(prepared)
    if not barriers or samples is None:
        return []
    s = prepared.scenario
    # The designer's V(0) over the file's own start only (no sweep, no set).
    own = dataclasses.replace(
        prepared,
        scenario=dataclasses.replace(
            s,
            sweep=dataclasses.replace(s.sweep, initial_error=0.0, theta_hat0_scale=[]),
            uncertainty=None,
        ),
    )
    lines = [
        "per barrier design, before any run: V(0) at the file's initial state "
        f"(and over a sweep's draws, |e_i(0)| <= {s.sweep.initial_error:g} Δ_i), "
        "the bound on |e_i| it certifies, β:"
    ]
    certificates = certify_scenario(prepared) or {}
    for name, design in barriers.items():
        V0 = initial_lyapunov(own, design, samples)["V0"]
        drawn = initial_lyapunov(prepared, design, samples)["V0"]
        ratio = design.certified_bound(V0) / prepared.Delta
        drawn_ratio = design.certified_bound(drawn) / prepared.Delta
        b = beta(prepared.gains, design.gain_at_zero())
        holds = "> 0" if b > 0 else "not > 0: the gain condition fails"
        line = (
            f"  {name}: V(0) = {V0:.5g}, certified |e_i|/Δ_i <= "
            f"{certified_text(ratio)} (joint {int(np.argmax(ratio)) + 1}); over "
            f"the draws V(0) <= {drawn:.5g}, |e_i|/Δ_i <= "
            f"{certified_text(drawn_ratio)}; β = {b:.4g} at e = 0 ({holds})"
        )
        c = certificates.get(name)
        if c is not None and c.e_bound is not None:
            a_priori = c.e_bound / prepared.Delta
            line += (
                f"; a-priori over the uncertainty: set V(0) <= {c.V0_bound:.5g}, "
                f"|e_i|/Δ_i <= {certified_text(a_priori)} (joint "
                f"{int(np.argmax(a_priori)) + 1})"
            )
        lines.append(line)
    return lines
