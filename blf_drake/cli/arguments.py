"""The command line's arguments: the parser of every subcommand, its help
text with the exit status (:data:`EXIT_STATUS`, a contract), and the output
paths' checks in :mod:`blf_drake.cli.output_paths`.

:mod:`blf_drake.cli.main` runs the commands; bad arguments exit here with status
:data:`EXIT_BAD_INPUT` and one line on stderr, as every bad input does.
"""

from __future__ import annotations

import argparse
import textwrap
from pathlib import Path

from blf_drake.cli.check_command import add_check_parser
from blf_drake.cli.identify_command import add_identify_parser
from blf_drake.cli.init_command import add_init_parser
from blf_drake.design.assess import DEFAULT_MARGIN
from blf_drake.scenario import shipped_scenarios

EXIT_OK, EXIT_FAILED, EXIT_BAD_INPUT, EXIT_WRITE_FAILED = 0, 1, 2, 3
EXIT_INTERRUPTED = 130
#: stdout's reader went away (``| head``): what a process SIGPIPE stops has.
EXIT_BROKEN_PIPE = 141


PROG = "python -m blf_drake"

#: What the exit status says, as ``--help`` and the README print it.
EXIT_STATUS = """\
exit status:
  0  every barrier design (log, tan) ended ok; a const or baseline run that
     left its bound is a result, not a failure
  1  a barrier design did not end ok (barrier_crossed, failed), or a
     simulation failed (max-period: in the run without sampling, T = 0;
     sweep: in any run, or runs the machinery could not run, listed;
     hardware: the loop stopped at the barrier or by its watchdog)
  2  bad input (arguments, scenario, output paths, a sweep file another
     sweep is writing): one line on stderr, nothing simulated
  3  an output could not be written (disk full, an I/O error, /dev/full):
     one line on stderr naming the option and the path; every file is
     written whole or not at all, so the one there before is left as it
     was, and the outputs written before it are kept
  130  interrupted (Ctrl-C): one line on stderr; a sweep keeps every
     finished run on disk, the hardware loop its log, run --json the designs
     already finished (marked "partial": true)
  141  the reader of stdout went away (piped into head): nothing on stderr,
     the outputs written so far kept

statuses of a run: ok; constraint_violated (a design without a barrier left
|e_i| < Δ_i and ran on); barrier_crossed (a barrier design reached Δ_i and
was stopped); failed (the simulation could not go on); max-period
--criterion lyapunov adds lyapunov_violated (the bound held, the Lyapunov
decrease did not)."""


def _wrap(text: str) -> str:
    return textwrap.fill(text, width=79)


class _Parser(argparse.ArgumentParser):
    def error(self, message: str):  # one line, status 2, like every bad input
        self.exit(EXIT_BAD_INPUT, f"{self.prog}: error: {message}\n")


class _HelpFormatter(argparse.RawDescriptionHelpFormatter):
    """Keeps the epilog's lines; adds the default to every option that has one
    (an option whose default is None says in its help what it does then)."""

    def _get_help_string(self, action: argparse.Action) -> str:
        text = action.help or ""
        if (
            action.option_strings
            # 'is': a default of 0 is shown (0 == False)
            and not any(action.default is x for x in (None, False, argparse.SUPPRESS))
            and "%(default)" not in text
        ):
            text += " (default: %(default)s)"
        return text


def parse_arguments(argv) -> argparse.Namespace:
    """The parsed command line (``argv`` None: sys.argv); exits with status 2
    and one line on stderr for bad arguments."""
    scenarios = ", ".join(shipped_scenarios())
    scenario_help = f"a shipped scenario ({scenarios}) or the path of a scenario file"
    common = dict(formatter_class=_HelpFormatter, epilog=EXIT_STATUS)
    parser = _Parser(
        prog=PROG,
        description=f"Run the scenarios of blf_drake. Shipped scenarios: {scenarios}.",
        **common,
    )
    commands = parser.add_subparsers(
        dest="command", required=True, parser_class=_Parser
    )
    run = commands.add_parser(
        "run",
        help="simulate every design of a scenario",
        description=_wrap(
            "Simulate every design of a scenario; print the comparison table, "
            "write the report, figures and animation."
        ),
        **common,
    )
    run.add_argument("scenario", help=scenario_help)
    run.add_argument(
        "--json", type=Path, metavar="OUT.json", help="write the report as JSON here"
    )
    run.add_argument(
        "--plots", type=Path, metavar="DIR", help="write figures (PNG) in this folder"
    )
    run.add_argument(
        "--html",
        type=Path,
        metavar="OUT.html",
        help="record one design's run with Meshcat into this self-contained HTML "
        "file (the run the table reports, recorded as it is simulated)",
    )
    run.add_argument(
        "--html-design",
        metavar="DESIGN",
        help="the design --html records (default: tan if the scenario has it, "
        "else the first)",
    )
    run.add_argument(
        "--log",
        type=Path,
        metavar="OUT.npz",
        help="write one design's run log here (blf_drake.model.run_log: t, q, v, "
        "the applied τ, joint names and units; the run the table reports)",
    )
    run.add_argument(
        "--log-design",
        metavar="DESIGN",
        help="the design --log writes (default: tan if the scenario has it, "
        "else the first)",
    )
    run.add_argument(
        "--duration",
        type=float,
        metavar="S",
        help="simulate this long [s] (default: the scenario's duration)",
    )
    add_max_steps_argument(run)
    period = commands.add_parser(
        "max-period",
        help="largest controller sample period at which each design keeps the bound",
        description=_wrap(
            "Per design, the largest controller sample period T at which the "
            "criterion still holds over the run. T = 0 is the continuous-time "
            "law (no sampling), run first: a design that fails there has no period."
        ),
        **common,
    )
    period.add_argument("scenario", help=scenario_help)
    period.add_argument(
        "--designs",
        nargs="+",
        metavar="DESIGN",
        help="only these designs (default: all; with --criterion lyapunov, those "
        "with a Lyapunov function)",
    )
    period.add_argument(
        "--duration",
        type=float,
        metavar="S",
        help="simulate this long [s] (default: the scenario's duration)",
    )
    add_max_steps_argument(period)
    period.add_argument(
        "--start", type=float, default=1e-3, help="first period tried [s]"
    )
    period.add_argument(
        "--limit", type=float, default=0.256, help="largest period tried [s]"
    )
    period.add_argument(
        "--rel-tol", type=float, default=0.05, help="relative width of the bracket"
    )
    period.add_argument(
        "--workers", type=int, default=1, help="designs searched in parallel"
    )
    period.add_argument(
        "--criterion",
        choices=("bound", "lyapunov"),
        default="bound",
        help="what must hold: the error bound, or also the Lyapunov decrease "
        "(a run where only that fails is lyapunov_violated)",
    )
    period.add_argument(
        "--json", type=Path, metavar="OUT.json", help="write the results as JSON here"
    )
    from blf_drake.sweep.dask_pool import CONNECT_TIMEOUT_S
    from blf_drake.sweep.run_pool import MAX_WORKERS_PER_CORE
    from blf_drake.sweep.watchdog import GRACE_S

    sweep = commands.add_parser(
        "sweep",
        help="seeded Monte Carlo runs of a scenario",
        description=_wrap(
            "Seeded Monte Carlo runs of a scenario (its sweep: section says what "
            "is drawn), here, on local processes or on a Dask cluster, then a "
            "summary per design, split by whether the theorem's conditions held "
            "on the run. A simulation the machinery could not run (a worker "
            "died) is retried; one still not run is reported, with status 1. "
            "Ctrl-C stops the sweep with status 130, every finished run kept."
        ),
        **common,
    )
    sweep.add_argument("scenario", help=scenario_help)
    sweep.add_argument("--runs", type=int, required=True, help="number of runs")
    sweep.add_argument(
        "--workers",
        type=int,
        default=1,
        help=f"local worker processes, at most {MAX_WORKERS_PER_CORE} per core, "
        "never more than the simulations (1: run here, in order, or in one "
        "process with --run-timeout)",
    )
    sweep.add_argument(
        "--scheduler",
        metavar="ADDRESS",
        help="run on a Dask cluster (pip install 'blf_drake[cluster]'): a running "
        "scheduler's address (tcp://HOST:8786; one that does not answer as a "
        f"scheduler within {CONNECT_TIMEOUT_S:g} s is refused, status 2), or "
        "local:W for a cluster of W worker processes started for the sweep (as "
        "--workers: a cap, never more than the simulations)",
    )
    sweep.add_argument(
        "--run-timeout",
        type=float,
        metavar="S",
        help="a simulation still running after S seconds stops and is recorded "
        "as failed, timed out (default: no limit); one whose worker is not back "
        f"{GRACE_S:g} s later (stopped, or stuck in C++) is recorded so by the "
        "sweep and its worker process killed (on a scheduler the sweep did not "
        "start: its task cancelled, the worker left as it is)",
    )
    sweep.add_argument(
        "--json",
        type=Path,
        metavar="OUT.jsonl",
        help="JSON lines, one per run, appended as runs finish (rerun to resume; "
        "the file's header must be the same experiment)",
    )
    sweep.add_argument(
        "--plots",
        type=Path,
        metavar="DIR",
        help="write figures (PNG) in this folder: per design the distribution "
        "of max |e_i|/Δ_i, also by the theorem's conditions, and against the "
        "true arm drawn",
    )
    sweep.add_argument("--seed", type=int, default=0, help="seed of the draws")
    sweep.add_argument(
        "--vertices",
        action="store_true",
        help="draw each range of the scenario's uncertainty: set at one of its "
        "ends (the set's corners) instead of uniformly",
    )
    sweep.add_argument(
        "--duration",
        type=float,
        metavar="S",
        help="simulate this long [s] (default: the scenario's duration)",
    )
    add_max_steps_argument(sweep)
    sweep.add_argument(
        "--designs",
        nargs="+",
        metavar="DESIGN",
        help="only these designs (default: all)",
    )
    design = commands.add_parser(
        "design",
        help="choose the barrier gains and kn from the theorem's conditions",
        description=_wrap(
            "Chooses, for log and tan, the barrier gains k_i (so Ke(0)) and kn "
            "that satisfy the theorem's gain condition with a margin while "
            "making the closed loop as slow as the scenario's alpha and Kr "
            "allow; prints the chosen gains, beta, every condition's margin, "
            "the fastest rate, RK2's largest stable step, the predicted largest "
            "sample period, the certified bound and the peak torque, beside the "
            "scenario's own gains judged the same way."
        ),
        **common,
    )
    add_design_arguments(design)
    certify = commands.add_parser(
        "certify",
        help="bound |e_i| before any run, over the scenario's uncertainty: set",
        description=_wrap(
            "Bounds V(0) over every arm and initial state of the scenario's "
            "uncertainty: section and prints, per barrier design, the bound on "
            "|e_i| it certifies before any run, with what is proven and what "
            "is sampled."
        ),
        **common,
    )
    certify.add_argument("scenario", help=scenario_help)
    certify.add_argument(
        "--json", type=Path, metavar="OUT.json", help="write the certificate here"
    )
    add_hardware_parsers(commands, common, scenario_help)
    add_identify_parser(commands, common, scenario_help)
    add_check_parser(commands, common, scenario_help)
    add_init_parser(commands, common)
    return parser.parse_args(argv)


def add_max_steps_argument(parser: argparse.ArgumentParser) -> None:
    """``--max-steps N``: the step budget of each run (simulator.max_steps)."""
    parser.add_argument(
        "--max-steps",
        type=int,
        metavar="N",
        help="stop a run after N integrator steps, and refuse one predicted to "
        "take more (default: the scenario's simulator.max_steps, 500000)",
    )


def add_design_arguments(parser: argparse.ArgumentParser) -> None:
    """The arguments of ``python -m blf_drake design``."""
    parser.add_argument(
        "scenario", help="a shipped scenario name (e.g. paper) or a path"
    )
    parser.add_argument(
        "--write",
        type=Path,
        metavar="OUT.yaml",
        help="write the scenario with the designed gains here",
    )
    parser.add_argument(
        "--json", type=Path, metavar="OUT.json", help="write the report as JSON here"
    )
    parser.add_argument(
        "--plots",
        type=Path,
        metavar="DIR",
        help="write the trade-off figures (PNG) in this folder",
    )
    parser.add_argument(
        "--hold",
        type=float,
        help="largest |e_i|/Δ_i the errors may reach while θ̂ has not learned "
        "(default: halfway from the largest initial error to 1)",
    )
    parser.add_argument(
        "--write-failing",
        action="store_true",
        help="write --write even where a designed gain fails one of the "
        "designer's own conditions (otherwise nothing is written, status 1)",
    )
    parser.add_argument(
        "--ignore-effort-limits",
        action="store_true",
        help="let τ(0) at the worst initial error exceed the model's effort limits",
    )
    parser.add_argument(
        "--margin",
        type=float,
        default=DEFAULT_MARGIN,
        help="required (λmin(Ke α) − 1/(4 kn)) / λmin(Ke α)",
    )


def add_hardware_parsers(commands, common: dict, scenario_help: str) -> None:
    """The parsers of ``hardware`` and ``sim-robot`` (:mod:`blf_drake.hardware`)."""
    lcm_help = "the LCM URL: udpm://MULTICAST_IP:PORT[?ttl=0] or memq://"
    robot_help = "iiwa (lcmt_iiwa_*, torque-only) or panda (lcmt_panda_*, torque)"
    hardware = commands.add_parser(
        "hardware",
        help="run a barrier design against a robot over LCM, in real time",
        description=_wrap(
            "Runs the scenario's law, sampled at each status of the robot "
            "(1 kHz), against Drake's iiwa or Panda driver over LCM: no command "
            "in the first 0.25 s; stops commanding when the trajectory ends, a "
            "measured |e_i| reaches Δ_i, no status comes for --watchdog s, or "
            "Ctrl-C. Exit 0 done, 1 stopped, 2 bad input, 3 an output not "
            "written, 130 Ctrl-C."
        ),
        **common,
    )
    hardware.add_argument("scenario", help=scenario_help)
    hardware.add_argument(
        "--design", default="tan", help="a barrier design of the scenario"
    )
    hardware.add_argument("--robot", required=True, help=robot_help)
    hardware.add_argument(
        "--lcm", default="udpm://239.255.76.67:7667?ttl=0", help=lcm_help
    )
    hardware.add_argument(
        "--duration",
        type=float,
        metavar="S",
        help="run this long [s], within the scenario's duration (default: it)",
    )
    hardware.add_argument(
        "--json", type=Path, metavar="OUT.json", help="write the report as JSON here"
    )
    hardware.add_argument(
        "--log",
        type=Path,
        metavar="OUT.npz",
        help="write t, q, v, τ commanded, τ measured here (blf_drake.hardware.records; "
        "also a run log, blf_drake.model.run_log)",
    )
    hardware.add_argument(
        "--watchdog",
        type=float,
        metavar="S",
        help="stop when no status came for this long (default: 5 periods, 5 ms)",
    )
    sim = commands.add_parser(
        "sim-robot",
        help="a simulated robot behind its driver, over LCM",
        description=_wrap(
            "Simulates the scenario's true arm behind a simulated iiwa or Panda "
            "driver (gravity compensation on the nominal model, start guard, "
            "hold on an expired command, effort clipping; the Panda's filter and "
            "rate limit), a status every 1 ms, until SIGINT, SIGTERM or "
            "--duration; its own report in --json."
        ),
        **common,
    )
    sim.add_argument("scenario", help=scenario_help)
    sim.add_argument("--robot", required=True, help=robot_help)
    sim.add_argument("--lcm", default="udpm://239.255.76.67:7667?ttl=0", help=lcm_help)
    mode = sim.add_mutually_exclusive_group()
    mode.add_argument(
        "--realtime",
        action="store_true",
        help="a status every 1 ms of the wall clock (the default)",
    )
    mode.add_argument(
        "--lockstep",
        action="store_true",
        help="advance one period per command received (deterministic, for tests)",
    )
    sim.add_argument(
        "--duration", type=float, metavar="S", help="stop at this simulated time [s]"
    )
    sim.add_argument(
        "--json", type=Path, metavar="OUT.json", help="write its report as JSON here"
    )
    sim.add_argument(
        "--low-pass-hz",
        type=float,
        default=30.0,
        help="the Panda's command filter cutoff [Hz], as drake-franka-driver's "
        "--low_pass_freq (0: none)",
    )
    sim.add_argument(
        "--rate-limit",
        type=float,
        default=1000.0,
        help="the Panda's torque rate limit [N·m/s], libfranka's (0: none)",
    )
