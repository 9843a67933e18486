"""What a run shows, and whether the theorem's premises held on it.

- :mod:`.metrics`: the metrics and certificates the comparison table
  reports, and the theorem checked on a run;
- :mod:`.premises`: each premise of the theorem as it held on a run;
- :mod:`.solution`: the premise ``accurate_solution``, decided interval by
  interval of the log (from the log, or by solving the interval again);
- :mod:`.guarantee`: whether the run kept what the theorem promises, and
  when it entered the gain's cap;
- :mod:`.chi_bound`: ρ1, ρ2 of eq. (17), estimated and checked;
- :mod:`.batched`: the analysis series (e, r, V, V̇, χ) computed after a
  run over all its samples at once.

Uses: :mod:`blf_drake.law`, :mod:`blf_drake.model`, :mod:`blf_drake.systems`
(a run's :class:`~blf_drake.systems.simulation.SimulationResult`).
"""
