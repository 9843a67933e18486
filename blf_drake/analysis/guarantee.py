"""Whether a run kept what the theorem promises (V non-increasing, every
|e_i| below Δ_i and below the bound certified by V at each segment's start),
and when its measured error entered the barrier gain's cap."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from pydrake.systems.framework import Context

from blf_drake.analysis.premises import (
    inside_domain,
    lyapunov_tolerance,
    sample_segments,
    when_text,
)
from blf_drake.formatting import seconds
from blf_drake.law.barriers import GainDesign
from blf_drake.systems.simulation import SimulationResult


def guarantee(
    result: SimulationResult,
    design: GainDesign,
    true_arm: Sequence[tuple[float, Context]],
    accuracy: float,
) -> tuple[bool, str]:
    """Whether the run kept what the theorem promises, and what it did not.

    The promise: V non-increasing (no rise between samples above
    :func:`lyapunov_tolerance`, within each segment of one true arm) and,
    for a barrier design, every |e_i| < Δ_i and |e_i| ≤ the certified
    bound from V at the segment's start (V(0), then V just after each
    change of the arm). A run that stopped early did not keep it. ``const``
    promises no bound on e.
    """
    problems = []
    t = result.t
    if result.status not in ("ok", "constraint_violated"):
        problems.append(f"the run ended with status {result.status}")
    segment = sample_segments(result, true_arm)
    inside = inside_domain(result, design)
    tolerance = lyapunov_tolerance(accuracy, result.V[0])
    # V is not defined past Δ: the crossing is the check below.
    same = (segment[1:] == segment[:-1]) & inside[1:] & inside[:-1]
    dV = np.diff(result.V)
    rose = same & ~(dV <= tolerance)  # NaN counts as a rise
    if np.any(rose):
        problems.append(
            f"V rose by more than {tolerance:.3g} over "
            f"{int(np.count_nonzero(rose))} of {len(dV)} log intervals (first "
            f"up to t = {seconds(t[1:][np.argmax(rose)])} s), by up to "
            f"{np.nanmax(np.where(rose, dV, -np.inf)):.3g}"
        )
    if design.constrains_error:
        e = np.abs(result.qd - result.q)
        ratio = e / design.Delta
        out = np.any(ratio >= 1.0, axis=1)
        if np.any(out):
            problems.append(
                f"|e_i| reached Δ_i at {when_text(t, out)}, up to "
                f"{np.max(ratio):.6g} Δ_i"
            )
        elif result.crossing is not None:
            problems.append(
                f"|e_i| reached Δ_i at t = {seconds(result.crossing['time'])} s, "
                "between "
                f"two log samples ({np.max(result.crossing['abs_e_over_delta']):.6g}"
                " Δ_i)"
            )
        starts = [result.V_initial] + [c["V_after"] for c in result.plant_changes]
        bounds = np.array(
            [design.certified_bound(V0) for V0 in starts[: segment.max() + 1]]
        )
        over = np.any(e > bounds[segment], axis=1)
        if np.any(over):
            problems.append(
                f"|e_i| exceeded the certified bound at {when_text(t, over)}"
            )
    if problems:
        return False, "; ".join(problems)
    kept = "V non-increasing"
    if design.constrains_error:
        kept = "every |e_i| < Δ_i, V non-increasing, |e_i| ≤ the certified bound"
    return True, f"{kept} at all {len(t)} samples"


def barrier_domain(
    result: SimulationResult, design: GainDesign, sample_period: float = 0.0
) -> tuple[int | None, float | None]:
    """(how many samples, the first one's time) at which the error the
    controller measured had some |e_i| at or past the barrier's cap, where
    the law held its gain (:meth:`blf_drake.law.barriers.GainDesign.held_at_cap`).
    Never for ``const``.

    The samples are the log's (the controller's logged ``tracking_error``)
    and, for a controller that reads the state continuously
    (``sample_period`` 0), the ends of the integrator's steps between them
    at which the barrier monitor saw it (``result.cap_times``): a run that
    passed the cap between two log samples counts. (None, None) where the
    measured error was not logged sample by sample.
    """
    if result.e is None or len(result.e) != len(result.t):
        return None, None
    held = np.any(design.held_at_cap(result.e), axis=1)
    times = result.t[held]
    if sample_period <= 0 and result.cap_times is not None:
        between = result.cap_times[~np.isin(result.cap_times, result.t)]
        times = np.concatenate([times, between])
    if times.size == 0:
        return 0, None
    return int(times.size), float(np.min(times))
