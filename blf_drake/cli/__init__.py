"""``python -m blf_drake``: the command line.

- :mod:`.main`: :func:`.main.main` and the ``run`` command;
- :mod:`.arguments`: every subcommand's arguments, the help text and the
  exit status (a contract);
- :mod:`.output_paths`: output paths checked before anything runs;
- :mod:`.period_command`, :mod:`.sweep_command`, :mod:`.design_command`:
  the other subcommands.

Uses everything but :mod:`blf_drake.bench`.
"""
