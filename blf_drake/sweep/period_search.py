"""The largest controller sample period at which a design keeps its bound.

:func:`largest_sample_period` finds, for one design of a scenario, the
largest controller sample period T at which |e_i| < Δ_i still holds over the
run: a geometric scan T = T0, 2 T0, 4 T0, … up to the first failure, then
bisection (in log T) of the last bracket (:func:`bracket_threshold`).
"Holds" is judged by the simulator's monitor at every accepted step, and a
run stops at its first violation; with ``criterion='lyapunov'`` the
Lyapunov decrease must hold at every logged sample as well. Nothing
guarantees that holding is monotone in T: the result is one bracket [holds
at T_lo, fails at T_hi], found from below. ``python -m blf_drake
max-period`` runs it.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable

import numpy as np

from blf_drake.analysis.metrics import VDOT_SLACK
from blf_drake.scenario import (
    PreparedScenario,
    ScenarioError,
    build_loop,
    complete_analysis,
    report_design,
)
from blf_drake.systems.simulation import Simulate


@dataclasses.dataclass
class PeriodSearch:
    """The outcome of :func:`largest_sample_period` for one design.

    ``holds_continuous``: whether the bound held with the continuous-time law
    (if not, no period is searched and both periods are None).
    ``largest_holding``: the largest T tried at which it held (None if it
    failed at the first T tried); ``smallest_failing``: the smallest T tried
    above it at which it failed (None if it held up to ``limit``).
    ``trials``: every (T, status) run, in order; T = 0 is continuous time.
    """

    design: str
    holds_continuous: bool
    largest_holding: float | None
    smallest_failing: float | None
    trials: list[tuple[float, str]]


def bracket_threshold(
    holds: Callable[[float], bool],
    start: float,
    limit: float,
    rel_tol: float,
) -> tuple[float | None, float | None]:
    """(T_lo, T_hi): ``holds(T_lo)``, not ``holds(T_hi)``, T_hi ≤ T_lo (1 + rel_tol).

    Scans T = start, 2 start, … (at most ``limit``) to the first failure,
    then bisects the bracket geometrically (ending early where it stops
    narrowing: no double between its ends). T_lo is None if ``holds(start)``
    fails; T_hi is None if it holds up to ``limit``.
    """
    if not (0 < start <= limit) or not rel_tol > 0:
        raise ValueError(
            f"start = {start}, limit = {limit}, rel_tol = {rel_tol}: need "
            "0 < start <= limit and rel_tol > 0"
        )
    lo, hi = None, None
    T = start
    while True:
        if not holds(T):
            hi = T
            break
        lo = T
        if T >= limit:
            return lo, None
        T = min(2.0 * T, limit)
    if lo is None:
        return None, hi
    while hi > lo * (1.0 + rel_tol):
        mid = float(np.sqrt(lo * hi))
        if not lo < mid < hi:  # two adjacent doubles: the bracket cannot narrow
            break
        if holds(mid):
            lo = mid
        else:
            hi = mid
    return lo, hi


#: What must hold for a sample period to pass (see :func:`run_with_period`).
CRITERIA = ("bound", "lyapunov")


def run_with_period(
    prepared: PreparedScenario,
    design: str,
    period: float,
    duration: float,
    criterion: str = "bound",
) -> str:
    """Simulates ``design`` sampled every ``period`` (0: continuous): 'ok' or why not.

    ``criterion='bound'``: |e_i| < Δ_i throughout; no logging, and the run
    stops at the first |e_i| ≥ Δ_i, whatever the design: 'barrier_crossed'
    for a barrier design, 'constraint_violated' for another (the statuses of
    :data:`blf_drake.systems.simulation.STATUSES`). ``'lyapunov'``: also the
    Lyapunov decrease at every logged sample — the paper's V̇ ≤ −β‖x‖² for
    log, tan, const; V̇ ≤ 0 for slotine_li ('lyapunov_violated' if it
    fails); designs without a Lyapunov function are refused.
    """
    if criterion not in CRITERIA:
        raise ValueError(f"criterion = '{criterion}': choose one of {CRITERIA}")
    lyapunov = criterion == "lyapunov"
    if lyapunov and design not in prepared.designs and design != "slotine_li":
        raise ScenarioError(
            f"design '{design}' has no Lyapunov function: use criterion 'bound'"
        )
    sampled = dataclasses.replace(prepared, sample_period=period)
    # The bound needs no log (the monitor sees every step); V̇ is read off it.
    loop = build_loop(sampled, design, **({} if lyapunov else {"log_period": None}))
    barrier = loop.stop_at_barrier
    loop.stop_at_barrier = True
    result = Simulate(
        loop,
        duration,
        prepared.q0,
        prepared.v0,
        prepared.integrator,
        plant_changes=prepared.true_arm.changes(),
    )
    if result.status == "barrier_crossed" and not barrier:
        return "constraint_violated"  # stopped here only to save the run's time
    if not lyapunov or result.status != "ok":
        return result.status
    complete_analysis(sampled, loop, result)
    report = report_design(sampled, result)
    holds = report.get("vdot_bound_holds", report["max_Vdot"] <= VDOT_SLACK)
    return "ok" if holds else "lyapunov_violated"


#: A run must hold at least this many samples of the largest period tried
#: (a period near the run's length says nothing of the law).
MIN_PERIODS_PER_RUN = 3
#: The narrowest relative bracket: a bracket of two adjacent doubles (1e-16)
#: never narrows, so a smaller tolerance would search for ever.
MIN_REL_TOL = 1e-6


def check_search(
    start: float, limit: float, rel_tol: float, duration: float, names=None
) -> None:
    """Refuses (ScenarioError) a search that cannot mean anything: periods
    not 0 < start ≤ limit, a tolerance below :data:`MIN_REL_TOL`, and a run
    shorter than :data:`MIN_PERIODS_PER_RUN` of the largest period tried
    (a period longer than the run says nothing of the law). ``names``: how
    the caller calls (start, limit, rel_tol, duration)."""
    start_name, limit_name, tol_name, duration_name = names or (
        "start",
        "limit",
        "rel_tol",
        "duration",
    )
    if not (0 < start <= limit):
        raise ScenarioError(
            f"{start_name} = {start}, {limit_name} = {limit}: need 0 < "
            f"{start_name} <= {limit_name}"
        )
    if not rel_tol >= MIN_REL_TOL:
        raise ScenarioError(
            f"{tol_name} = {rel_tol}: must be >= {MIN_REL_TOL:g} (a bracket of "
            "two adjacent doubles never narrows further)"
        )
    if duration < MIN_PERIODS_PER_RUN * limit:
        raise ScenarioError(
            f"{limit_name} = {limit:g} s: a run of {duration:g} s holds fewer "
            f"than {MIN_PERIODS_PER_RUN} of its samples; give {limit_name} <= "
            f"{duration / MIN_PERIODS_PER_RUN:g} s or {duration_name} >= "
            f"{MIN_PERIODS_PER_RUN * limit:g} s"
        )


def largest_sample_period(
    prepared: PreparedScenario,
    design: str,
    *,
    start: float = 1e-3,
    limit: float = 0.256,
    rel_tol: float = 0.05,
    duration: float | None = None,
    criterion: str = "bound",
    progress: Callable[[str, float, str], None] | None = None,
) -> PeriodSearch:
    """The largest sample period at which ``design`` keeps |e_i| < Δ_i.

    See the module docstring; ``duration`` overrides the scenario's,
    ``criterion`` is that of :func:`run_with_period`, and
    ``progress(design, T, status)`` is called after every run.
    """
    duration = prepared.scenario.duration if duration is None else duration
    check_search(start, limit, rel_tol, duration)
    trials: list[tuple[float, str]] = []

    def run(period: float) -> bool:
        status = run_with_period(prepared, design, period, duration, criterion)
        trials.append((period, status))
        if progress is not None:
            progress(design, period, status)
        return status == "ok"

    if not run(0.0):
        return PeriodSearch(design, False, None, None, trials)
    lo, hi = bracket_threshold(run, start, limit, rel_tol)
    return PeriodSearch(design, True, lo, hi, trials)
