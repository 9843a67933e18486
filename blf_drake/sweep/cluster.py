"""Where a sweep's runs execute: a local process pool or a Dask cluster.

A :class:`RunPool` (:mod:`.run_pool`) is what
:func:`blf_drake.sweep.tasks.run_tasks` hands the tasks to:
:class:`ProcessPool` (:mod:`.local_pool`: W local processes that watch
their parent and ignore Ctrl-C, one task each at a time, a process that
dies or is killed replaced), :class:`DaskPool` (:mod:`.dask_pool`: a
running Dask scheduler's address, asked first within a bound
(:mod:`.handshake`), or a ``LocalCluster`` of W processes started for the
sweep), :class:`BorrowedExecutor` (any ``concurrent.futures.Executor`` the
caller owns). However the sweep ends, a pool it started is closed and its
workers with it; a Ctrl-C cancels what is queued and stops what runs.
"""

from __future__ import annotations

from blf_drake.sweep.dask_pool import (
    CONNECT_TIMEOUT_S,
    DaskPool,
    SchedulerSpec,
    parse_scheduler,
)
from blf_drake.sweep.local_pool import ProcessPool
from blf_drake.sweep.run_pool import BorrowedExecutor, RunPool, as_pool

__all__ = [
    "CONNECT_TIMEOUT_S",
    "BorrowedExecutor",
    "DaskPool",
    "ProcessPool",
    "RunPool",
    "SchedulerSpec",
    "as_pool",
    "parse_scheduler",
]
