"""``python -m blf_drake identify LOG... --scenario SCENARIO [--write OUT.json]
[--plots DIR]``: the scenario's arm identified from run logs
(:mod:`blf_drake.model.run_log`) by :mod:`blf_drake.identification`.

It prints the fit (samples, condition number, held-out torque RMS per
joint, which bodies are physically valid for the consistent estimate and
for plain least squares) and writes the result file
(:data:`blf_drake.model.identified.IDENTIFICATION_KEYS`, a contract) that a
scenario starts from with ``theta_hat0: OUT.json``. Logs of another arm,
bad samples, and logs too short or too poorly excited are refused first
(one line, exit 2).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from blf_drake.atomic_files import write_file
from blf_drake.identification.consistent import PRIOR_WEIGHT
from blf_drake.identification.filtering import FilterSettings
from blf_drake.identification.identify import IdentificationSettings, identify
from blf_drake.identification.least_squares import CONFIDENCE
from blf_drake.model import run_log
from blf_drake.scenario import ScenarioError, load_scenario
from blf_drake.scenario.physical import make_plant


def add_identify_parser(commands, common: dict, scenario_help: str) -> None:
    """The ``identify`` subcommand's arguments."""
    parser = commands.add_parser(
        "identify",
        help="identify the arm's parameters from run logs",
        description=(
            "Identifies the scenario's arm from run logs (run --log, hardware "
            "--log, or a user's own): base parameters by weighted least squares "
            "and the full parameters, physically consistent, by an SDP; prints "
            "the held-out torque RMS and writes the estimate a scenario can "
            "start from (theta_hat0: OUT.json)."
        ),
        **common,
    )
    parser.add_argument(
        "logs",
        nargs="+",
        type=Path,
        metavar="LOG",
        help="run logs (.npz) of the scenario's arm",
    )
    parser.add_argument("--scenario", required=True, help=scenario_help)
    parser.add_argument(
        "--write", type=Path, metavar="OUT.json", help="write the identification here"
    )
    parser.add_argument(
        "--plots",
        type=Path,
        metavar="DIR",
        help="write the held-out torque and residual figures here",
    )
    parser.add_argument(
        "--cutoff",
        type=float,
        default=FilterSettings.cutoff,
        metavar="HZ",
        help="the zero-phase filter's cut-off",
    )
    parser.add_argument(
        "--prior-weight",
        type=float,
        default=PRIOR_WEIGHT,
        help="pull of the full parameters toward the nominal model "
        "(relative to the least excited direction)",
    )
    parser.add_argument(
        "--confidence",
        type=float,
        default=CONFIDENCE,
        help="confidence of the base parameters' ellipsoid",
    )


def identify_command(args: argparse.Namespace) -> int:
    """Identifies, prints, writes; returns 0."""
    # Outputs onto the logs it reads are refused by cli.output_paths.
    try:
        settings = IdentificationSettings(
            cutoff=args.cutoff,
            prior_weight=args.prior_weight,
            confidence=args.confidence,
        )
        if not 0.0 < settings.confidence < 1.0:
            raise ValueError(f"--confidence = {settings.confidence}: must be in (0, 1)")
        if not settings.prior_weight >= 0.0:
            raise ValueError(f"--prior-weight = {settings.prior_weight}: must be >= 0")
    except ValueError as error:
        raise ScenarioError(str(error)) from None
    scenario = load_scenario(args.scenario)
    plant = make_plant(scenario.arm_source())
    logs = []
    for path in args.logs:
        try:
            log = run_log.load(path)
            log.check_arm(plant)
        except ValueError as error:
            raise ScenarioError(f"{path}: {error}") from None
        logs.append(log)
    try:
        result = identify(logs, plant, settings, arm=scenario.arm_source().describe())
    except ValueError as error:
        raise ScenarioError(str(error)) from None
    report = result.json()
    _print_summary(scenario.name, report)
    if args.write:
        write_file(args.write, json.dumps(report, indent=2))
        print(f"wrote {args.write}")
    if args.plots:
        from blf_drake.outputs.identification_plots import (
            write_identification_figures,  # matplotlib only when asked for
        )

        for path in write_identification_figures(result, args.plots):
            print(f"wrote {path}")
    return 0


def _print_summary(name: str, report: dict) -> None:
    samples = report["samples"]
    print(
        f"scenario {name}: {report['arm']}, {samples['logged']} samples logged, "
        f"{samples['fitted']} fitted, {samples['held_out']} held out; "
        f"{len(report['theta_base'])} base parameters of "
        f"{len(report['theta_full'])}, condition number "
        f"{report['condition_number']:.4g}; {report['time_s']:.2f} s"
    )
    print(f"{'joint':16}{'held-out RMS':>14}{'relative':>10}{'least squares':>15}")
    ls = report["least_squares"]["torque_rms"]
    for joint, rms in report["torque_rms"].items():
        relative = "-" if rms["relative"] is None else f"{rms['relative']:.2e}"
        print(
            f"{joint:16}{rms['absolute']:14.4g}{relative:>10}"
            f"{ls[joint]['absolute']:15.4g}"
        )
    for label, bodies in (
        ("consistent", report["bodies"]),
        ("least squares", report["least_squares"]["bodies"]),
    ):
        invalid = [b for b, v in bodies.items() if not v["physically_valid"]]
        text = (
            "every body physically valid"
            if not invalid
            else (f"not physically valid: {', '.join(invalid)}")
        )
        print(f"{label}: {text}")
