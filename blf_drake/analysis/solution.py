"""Whether a run solved its closed loop accurately: the premise
``accurate_solution``, decided interval by interval of the log.

An exact solution satisfies V(t_j+1) − V(t_j) = ∫ V̇ dt over every log
interval, whatever V̇ does inside it. :func:`solution_accuracy` asks that of
each interval to the tolerance :func:`solution_tolerance`,
:data:`SOLUTION_RTOL` × max(1, |V(0)|), in two ways:

- from the log alone, where the logged V̇ resolves the integral: the
  four-point rule (the trapezoid corrected by the neighbouring samples,
  exact for cubics; the trapezoid at the ends of the log) matches V's
  change to the tolerance;
- elsewhere (V̇ changing faster than the log resolves, as it does near the
  barrier; a change of the true arm; a step that ended past Δ), the
  interval is solved again from its logged start at a tighter accuracy
  (:class:`~blf_drake.systems.interval_solver.IntervalSolver`) and its end
  compared: V at the end within the tolerance of the logged V; and a step
  that ended past some Δ_i only where the solution solved again reaches the
  gain's cap on that joint by then too (the crossing is then the loop's
  own, from another premise that failed; otherwise the step crossed the
  barrier numerically).

The tolerance does not depend on the run's length: each interval is judged
on its own, against the exact solution from its own start, so a converged
solution passes however long it runs, and it does not scale with the run's
``simulator.accuracy``: a run solved at 1e-2 is not accurate to 1e-6.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np
from pydrake.systems.framework import Context

from blf_drake.formatting import seconds
from blf_drake.law.barriers import BARRIER_CAP_MARGIN, GainDesign
from blf_drake.model.true_arm import segment_index
from blf_drake.systems.interval_solver import IntervalSolver
from blf_drake.systems.simulation import SimulationResult

#: The relative tolerance of V over one log interval (of V's scale
#: max(1, |V(0)|)): the default ``simulator.accuracy``. Near the barrier of
#: the paper scenario a run at accuracy 1e-6 is within 0.1 of it, one at
#: 1e-10 within 1e-3 of it.
SOLUTION_RTOL = 1e-6

#: How many steps the intervals solved again may take in all (the paper's
#: loop takes about 2,000 a second; a run that comes near its barrier once
#: needs about 500); past them the premise is not decided.
REFERENCE_STEP_BUDGET = 20_000

#: What to change where the solution was not accurate.
REMEDY = (
    "a smaller simulator.accuracy (or, for a fixed step, a smaller "
    "simulator.max_step_size or error_control: true) solves it more accurately"
)


def solution_tolerance(V0: float) -> float:
    """:data:`SOLUTION_RTOL` × max(1, |V(0)|): how far V over one log interval
    may be from the exact solution's from the same start."""
    return SOLUTION_RTOL * max(1.0, abs(V0))


def interval_integrals(t: np.ndarray, Vdot: np.ndarray, usable: np.ndarray):
    """∫V̇ dt over each log interval from the logged V̇: the four-point rule
    h/24 (−V̇_j−1 + 13 V̇_j + 13 V̇_j+1 − V̇_j+2) where the interval and its
    neighbours are equally long and ``usable`` (per interval), else the
    trapezoid."""
    h = np.diff(t)
    integral = 0.5 * h * (Vdot[1:] + Vdot[:-1])
    if len(h) >= 3:
        mid = h[1:-1]
        uniform = (np.abs(h[:-2] - mid) <= 1e-9 * mid) & (
            np.abs(h[2:] - mid) <= 1e-9 * mid
        )
        uniform &= usable[:-2] & usable[1:-1] & usable[2:]
        correction = mid / 24.0 * (-Vdot[:-3] + Vdot[1:-2] + Vdot[2:-1] - Vdot[3:])
        integral[1:-1] += np.where(uniform, correction, 0.0)
    return integral


def solution_accuracy(
    result: SimulationResult,
    design: GainDesign,
    true_arm: Sequence[tuple[float, Context]],
    reference: Callable[[], IntervalSolver] | None = None,
) -> tuple[bool | None, str]:
    """(holds: True, False or None where not decided, the detail in plain
    numbers): see the module docstring. ``reference`` makes the solver of
    the run's loop (called once, where an interval needs it); None: the
    intervals the log cannot decide leave the premise undecided."""
    t, V, Vdot = result.t, result.V, result.Vdot
    crossing = result.crossing
    if len(t) < 2 and crossing is None:
        return None, "not decided: no log interval to check"
    tolerance = solution_tolerance(V[0])
    tol_text = f"{tolerance:.3g} (= {SOLUTION_RTOL:g} × max(1, V(0)))"
    n = len(t) - 1
    segment = (
        np.zeros(len(t), dtype=int)
        if len(true_arm) <= 1
        else segment_index(t, true_arm)
    )
    e = result.qd - result.q
    inside = (
        np.all(np.abs(e) < design.Delta, axis=1)
        if design.constrains_error
        else np.ones(len(t), dtype=bool)
    )
    regular = (segment[1:] == segment[:-1]) & inside[1:] & inside[:-1]
    integral = interval_integrals(t, Vdot, regular)
    mismatch = np.abs(np.diff(V) - integral)
    by_log = regular & (mismatch <= tolerance)  # NaN is never within
    past = ~inside[1:] | ~inside[:-1]
    # Steps that ended past Δ first, then changes of the arm, then the
    # largest mismatches: the first interval off decides.
    unresolved = np.flatnonzero(regular & ~by_log)
    order = np.argsort(-np.nan_to_num(mismatch[unresolved], nan=np.inf))
    doubt = [
        *np.flatnonzero(past).tolist(),
        *np.flatnonzero(~regular & ~past).tolist(),
        *unresolved[order].tolist(),
    ]
    # A stop between two samples: the interval from the last one to the stop.
    stop = None
    if crossing is not None and crossing["time"] > t[-1]:
        stop = (len(t) - 1, crossing["time"], np.asarray(crossing["abs_e_over_delta"]))
    logged = (
        f"on {int(np.count_nonzero(by_log))} the logged V̇ integrates to it "
        "(four-point rule"
        + (
            f"; largest mismatch {np.max(mismatch[by_log]):.3g})"
            if any(by_log)
            else ")"
        )
    )
    if not doubt and stop is None:
        return True, (
            f"on each of the {n} log intervals V's change matches the closed "
            f"loop's to within {tol_text}: {logged}"
        )
    if reference is None:
        return None, (
            f"not decided: {len(doubt) + (stop is not None)} of {n} log intervals "
            "the logged V̇ does not resolve to the tolerance, and no solution of "
            "the loop to compare them with"
        )
    solver = reference()
    accuracy = f"accuracy {solver.accuracy:g}"
    steps, worst, solved, notes = 0, 0.0, 0, []
    tasks = ([stop] if stop is not None else []) + [
        (j, t[j + 1], np.abs(e[j + 1]) / design.Delta) for j in doubt
    ]
    for j, t_end, ratio_end in tasks:
        if steps >= REFERENCE_STEP_BUDGET:
            return None, (
                f"not decided: {len(tasks)} log intervals the logged V̇ does not "
                f"resolve to {tol_text}; {solved} solved again from their logged "
                f"start ({accuracy}) agree, the other {len(tasks) - solved} not "
                f"solved within the budget of {REFERENCE_STEP_BUDGET} steps"
            )
        end = solver.Solve(
            t[j],
            t_end,
            result.q[j],
            result.v[j],
            result.theta_hat[j],
            max_steps=REFERENCE_STEP_BUDGET - steps,
        )
        steps += end.steps
        span = f"from t = {seconds(t[j])} s to {seconds(t_end)} s"
        if not end.finished:
            why = (
                f"the budget of {REFERENCE_STEP_BUDGET} steps in all"
                if steps >= REFERENCE_STEP_BUDGET
                else "its state no longer finite or Drake stopped it"
            )
            return None, (
                f"not decided: the loop solved again {span} ({accuracy}) stopped "
                f"at t = {seconds(end.t)} s after {end.steps} steps ({why}); "
                f"{solved} of the {len(tasks)} intervals the logged V̇ does not "
                "resolve agree"
            )
        crossed = design.constrains_error and bool(np.any(ratio_end >= 1.0))
        if crossed:
            i = int(np.argmax(ratio_end))
            own = end.max_abs_e_over_delta[i] >= 1.0 - BARRIER_CAP_MARGIN
            what = (
                f"the step that ended at t = {seconds(t_end)} s put |e_{i + 1}| at "
                f"{ratio_end[i]:.7g} Δ_{i + 1}, past the barrier; solved again "
                f"from its state at t = {seconds(t[j])} s ({accuracy}) the loop "
            )
            if not own:
                return False, (
                    what + f"stays within {end.max_abs_e_over_delta[i]:.7g} "
                    f"Δ_{i + 1} by then: the step crossed the barrier numerically; "
                    + REMEDY
                )
            notes.append(
                what + f"reaches {end.max_abs_e_over_delta[i]:.7g} Δ_{i + 1} "
                "too: the crossing is the loop's own"
            )
            solved += 1
            continue
        difference = abs(V[j + 1] - end.V) if end.V is not None else np.nan
        if not difference <= tolerance:
            return False, (
                f"over the log interval {span} V went from {V[j]:.6g} to "
                f"{V[j + 1]:.6g}; solved again from its state at t = {seconds(t[j])} s "
                f"({accuracy}) the loop ends at V = {end.V:.6g}: {difference:.3g} "
                f"apart, more than the tolerance {tol_text}; " + REMEDY
            )
        worst = max(worst, difference)
        solved += 1
    intervals = n + (stop is not None)
    detail = (
        f"on each of the {intervals} log intervals V's change matches the "
        f"closed loop's to within {tol_text}: {logged}; on {solved} (where V̇ "
        "changes faster than the log resolves, the arm changed or a step "
        f"ended past Δ) the loop solved again from the logged start ({accuracy})"
        + (f" ends within {worst:.3g} of the logged V" if worst > 0 else " agrees")
    )
    return True, "; ".join([detail, *notes])
