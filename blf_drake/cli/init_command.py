"""``python -m blf_drake init MODEL_OR_DIRECTIVES --write OUT.yaml
[--duration S]``: a scenario for a new arm, its gains from the designer.

The skeleton (:func:`blf_drake.design.skeleton.skeleton_scenario`: the
joint count, a sine ramp about the middle of each joint's range within its
position and velocity limits, Δ, the initial error, θ̂(0) = 0, the exact
regressor) is designed (:func:`blf_drake.design.gains.design_gains`) and
written as a commented scenario file
(:func:`blf_drake.design.scenario_file.write_scenario`) that ``check`` and
``run`` take as it is. A designed scenario ``run`` would refuse (a stiff
arm past its step budget) is written with the refusal at its top, and said.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from blf_drake.design import report as design_report
from blf_drake.design import scenario_file
from blf_drake.design import skeleton as skeleton_file
from blf_drake.design.gains import design_gains
from blf_drake.design.report import vector_text
from blf_drake.design.skeleton import DURATION, skeleton_scenario
from blf_drake.model.arms import shipped_models
from blf_drake.scenario import ScenarioError


def add_init_parser(commands, common: dict) -> None:
    """The ``init`` subcommand's arguments."""
    parser = commands.add_parser(
        "init",
        help="write a scenario for a new arm, its gains from the designer",
        description=(
            "Writes a scenario for an arm: a sine ramp per joint about the middle "
            "of its range within its position and velocity limits, the bounds "
            "Δ, the initial error, and the gains design chooses for them, every "
            "value commented. Check it with `check`, run it with `run`."
        ),
        **common,
    )
    parser.add_argument(
        # dest scenario: the output checks refuse --write onto this file.
        "scenario",
        metavar="MODEL_OR_DIRECTIVES",
        help=f"a shipped model ({', '.join(shipped_models())}), a .urdf/.sdf "
        "file, or a YAML file with Drake's model directives (directives:, an "
        "optional package_map:)",
    )
    parser.add_argument(
        "--write",
        type=Path,
        required=True,
        metavar="OUT.yaml",
        help="write the scenario here",
    )
    parser.add_argument(
        "--duration",
        type=float,
        default=DURATION,
        metavar="S",
        help="the scenario's duration [s]",
    )


def init_command(args: argparse.Namespace) -> int:
    """Designs the skeleton, writes it, prints what it holds; returns 0."""
    if not args.duration > 0:
        raise ScenarioError(f"--duration = {args.duration}: must be > 0")
    skeleton = skeleton_scenario(args.scenario, args.duration)
    t, c = skeleton.trajectory, skeleton.controller
    print(
        f"arm {skeleton.arm_source().describe()}: {len(c.Delta)} joints; sine ramp "
        f"about {vector_text(t.offset)}, amplitude {vector_text(t.amplitude)}, "
        f"frequency {vector_text(t.frequency)} rad/s; Delta {vector_text(c.Delta)}; "
        "designing the gains",
        flush=True,
    )
    result = design_gains(skeleton)
    intro = (
        f"A scenario for arm {skeleton.arm_source().describe()}, written by "
        "`python -m blf_drake init`: per joint a sine ramp about the middle of "
        f"its range, its amplitude within {skeleton_file.RANGE_FRACTION:.0%} of "
        f"the half-range and its speed within {skeleton_file.SPEED_FRACTION:.0%} "
        "of the velocity limit (blf_drake.design.skeleton); Delta "
        f"{skeleton_file.DELTA_REVOLUTE:g} rad ({skeleton_file.DELTA_PRISMATIC:g} m), "
        "at most a quarter of the travel; e(0) = ±Delta/3; theta_hat(0) = 0. "
        "Edit the trajectory, then `python -m blf_drake design` this file again."
    )
    for line in design_report.step_lines(result):
        print(line)
    for name, assessment in result.designs.items():
        if assessment.failed_conditions:  # written all the same: a skeleton
            print(
                f"warning: design {name} fails the designer's own "
                f"{', '.join(assessment.failed_conditions)} (python -m blf_drake "
                f"design {args.write} prints them)"
            )
    scenario_file.write_scenario(result, args.write, intro)
    print(f"wrote {args.write}: python -m blf_drake check {args.write}")
    return 0
