"""Many runs of a scenario: Monte Carlo sweeps and the sample-period search.

- :mod:`.monte_carlo`: a scenario run many times with seeded draws;
- :mod:`.tasks` and :mod:`.cluster`: where the runs execute (a process pool,
  :mod:`.local_pool`, or a Dask cluster, :mod:`.dask_pool` and
  :mod:`.handshake`, behind :mod:`.run_pool`'s interface) and a run's time
  limit, kept by the worker and by the sweep (:mod:`.watchdog`);
- :mod:`.records`: the sweep's JSON lines file;
- :mod:`.summary`: the records summed up per design;
- :mod:`.period_search`: the largest controller sample period at which a
  design keeps its bound (``max-period``).

Uses: :mod:`blf_drake.scenario` and everything below it. Independent of
:mod:`blf_drake.design`.
"""
