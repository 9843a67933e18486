"""``python -m blf_drake``: the subcommands dispatched, bad input turned into
one line and exit status 2.

``run`` (:mod:`.run_command`), ``max-period`` (:mod:`.period_command`),
``sweep`` (:mod:`.sweep_command`), ``design`` (:mod:`.design_command`),
``certify`` (:mod:`.certify_command`), ``hardware`` and ``sim-robot``
(:mod:`.hardware_command`, :mod:`.sim_robot_command`), ``identify``
(:mod:`.identify_command`), ``check`` (:mod:`.check_command`), ``init``
(:mod:`.init_command`).
The exit status is a contract (:data:`EXIT_STATUS`): 0 when every barrier
design ended ``ok``, 1 when one did not (or a simulation failed), 2 for bad
input, which prints one line to stderr before anything is simulated; output
paths are checked then too (:mod:`.output_paths`); 3 when an output could not
be written (:class:`~blf_drake.atomic_files.WriteError`, one line naming the
option and the path).
"""

from __future__ import annotations

import os
import sys

from blf_drake.atomic_files import WriteError
from blf_drake.cli.arguments import (
    EXIT_BAD_INPUT,
    EXIT_BROKEN_PIPE,
    EXIT_INTERRUPTED,
    EXIT_STATUS,
    EXIT_WRITE_FAILED,
    PROG,
    parse_arguments,
)
from blf_drake.cli.certify_command import certify_command
from blf_drake.cli.check_command import check_command
from blf_drake.cli.design_command import design_command
from blf_drake.cli.hardware_command import hardware
from blf_drake.cli.identify_command import identify_command
from blf_drake.cli.init_command import init_command
from blf_drake.cli.output_paths import check_output_path, check_outputs, output_option
from blf_drake.cli.period_command import max_period
from blf_drake.cli.run_command import exit_status, run
from blf_drake.cli.sim_robot_command import sim_robot
from blf_drake.cli.sweep_command import record_status, sweep
from blf_drake.outputs.tables import format_table
from blf_drake.scenario import ScenarioError

__all__ = [
    "EXIT_STATUS",
    "check_output_path",
    "exit_status",
    "format_table",
    "main",
    "record_status",
]


def main(argv=None) -> int:
    """Runs the command line; returns the exit status (see :data:`EXIT_STATUS`)."""
    args = parse_arguments(argv)
    try:
        check_outputs(args)
        if args.command == "max-period":
            return max_period(args)
        if args.command == "sweep":
            return sweep(args)
        if args.command == "design":
            return design_command(args)
        if args.command == "certify":
            return certify_command(args)
        if args.command == "hardware":
            return hardware(args)
        if args.command == "sim-robot":
            return sim_robot(args)
        if args.command == "identify":
            return identify_command(args)
        if args.command == "check":
            return check_command(args)
        if args.command == "init":
            return init_command(args)
        return run(args)
    except ScenarioError as error:
        print(f"{PROG}: error: {error}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt as interrupt:  # Ctrl-C: one line, 130
        kept = f" {interrupt}" if str(interrupt) else ""
        print(f"{PROG}: interrupted{kept}", file=sys.stderr)
        return EXIT_INTERRUPTED
    except WriteError as error:  # after the work: the disk full, an I/O error
        print(
            f"{PROG}: error: {output_option(args, error.filename)}: not written "
            f"({error.strerror}); what it held before is kept",
            file=sys.stderr,
        )
        return EXIT_WRITE_FAILED
    except BrokenPipeError:  # stdout's reader left (`| head`): no complaint
        _silence_stdout()
        return EXIT_BROKEN_PIPE
    except OSError as error:  # not an output's write (those are WriteError)
        print(f"{PROG}: error: {error}", file=sys.stderr)
        return EXIT_BAD_INPUT


def _silence_stdout() -> None:
    """stdout onto /dev/null, so that Python's flush at exit finds no broken
    pipe to complain about (the recipe of Python's signal documentation)."""
    devnull = os.open(os.devnull, os.O_WRONLY)
    os.dup2(devnull, sys.stdout.fileno())
    os.close(devnull)
