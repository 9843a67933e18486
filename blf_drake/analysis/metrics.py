"""Metrics and certificates of a run: what the comparison table reports.

The certified bound comes from V(0) alone (see :mod:`blf_drake.law.barriers`):
it holds wherever V never grows, i.e. where the theorem's premises hold.
:func:`theorem_check` states each premise as it held on a run
(:data:`PREMISES`) and whether the run kept what the theorem promises.
Everything else is read off the logged time series (1 ms or finer).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.framework import Context

from blf_drake.analysis import batched
from blf_drake.analysis.guarantee import barrier_domain, guarantee
from blf_drake.analysis.premises import PREMISES, RunConditions, premises
from blf_drake.law.barriers import BARRIER_CAP_MARGIN, GainDesign
from blf_drake.law.control_law import ControlGains, gain_condition_margin
from blf_drake.model.batched_dynamics import BatchedInverseDynamics
from blf_drake.model.desired_regressor import sample_trajectory
from blf_drake.model.trajectories import DesiredTrajectory
from blf_drake.systems.simulation import SimulationResult

__all__ = ["PREMISES", "RunConditions"]


#: Relative slack of the V̇ ≤ −β‖x‖² check (V̇ is exact up to rounding).
VDOT_TOLERANCE = 1e-9
#: Slack of "V̇ ≤ 0" on a run's max V̇ (sweeps, the sample-period search).
VDOT_SLACK = 1e-9


#: The keys of a design's entry in the JSON report (a contract).
REPORT_KEYS = (
    "max_abs_e_over_delta",
    "violated",
    "first_violation_time",
    "final_abs_e",
    "rms_e",
    "max_abs_tau",
    "theta_hat_final",
    "V_initial",
    "V_final",
    "max_Vdot",
    "certified_e_bound",
    "gain_condition_holds",
    "steps",
    "wall_time_s",
    "status",
    "message",
)


#: Keys added by :func:`theorem_check` where the true model is at hand.
THEOREM_KEYS = (
    "chi_bound_holds",
    "worst_chi_ratio",
    "beta_min",
    "vdot_bound_holds",
    "theorem_conditions_hold",
    "premises",
    "guarantee_observed",
    "guarantee_detail",
    "barrier_domain_samples",
    "barrier_domain_first_time",
)


#: What a certified bound at the gain's cap means (the run's and the sweep's
#: summaries say it).
CAP_NOTE = (
    "the certificate leaves no margin from Δ_i in double precision (a larger k "
    "leaves one)"
)


def joints_at_cap(report: dict, Delta) -> list[int] | None:
    """The joints i (from 0) whose ``certified_e_bound`` reaches the barrier
    gain's cap, (1 − 1e-6) Δ_i: there V(0) certifies nothing the barrier can
    hold short of Δ_i in floating point. None: the report has no certified
    bound (const, the baselines)."""
    bound = report.get("certified_e_bound")
    if bound is None:
        return None
    cap = (1.0 - BARRIER_CAP_MARGIN) * np.asarray(Delta, dtype=float)
    return [int(i) for i in np.flatnonzero(np.asarray(bound, dtype=float) >= cap)]


def gain_condition_holds(design: GainDesign, gains: ControlGains) -> bool:
    """λmin(Ke(0) α) > 1/(4 kn): the theorem's gain condition at e = 0.

    For the barrier designs Ke grows with |e|, so it then holds everywhere.
    """
    return gain_condition_margin(gains, design.gain_at_zero()) > 0.0


def tracking_error_of(result: SimulationResult) -> np.ndarray:
    """e = qd − q at the logged samples."""
    return result.qd - result.q


def lyapunov_rate_bound(
    gains: ControlGains, r: np.ndarray, e: np.ndarray, Ke: np.ndarray
) -> np.ndarray:
    """−β(t)‖x(t)‖², x = [r; e], eq. (33), β of eq. (32) at each sample."""
    b = batched.betas(gains, Ke)
    return -b * (np.sum(r**2, axis=1) + np.sum(e**2, axis=1))


def theorem_check(
    result: SimulationResult,
    plant: MultibodyPlant,
    trajectory: DesiredTrajectory,
    gains: ControlGains,
    true_arm: Sequence[tuple[float, Context]] = (),
    *,
    design: GainDesign,
    conditions: RunConditions,
) -> dict:
    """The proof's premises and conclusion, evaluated on a run's samples.

    χ is the true arm's: ``true_arm`` is [(t_0 = 0, context), (t_1,
    context), …], contexts of ``plant`` holding the true parameters in force
    from each t_k on (:meth:`blf_drake.model.true_arm.TrueArm.segments`; a sample at
    exactly t_k > 0 is the one before the change); empty: the plant's
    default parameters throughout.

    ``chi_bound_holds``: ‖χ‖ ≤ ρ1‖e‖ + ρ2‖r‖ (eq. (17)) at every logged
    sample, χ from the true model; ``worst_chi_ratio`` is the largest
    ‖χ‖ / (ρ1‖e‖ + ρ2‖r‖). ``beta_min``: the least β of eq. (32) along
    the run. ``vdot_bound_holds``: V̇ ≤ −β‖x‖² (eq. (33)) at every sample,
    within :data:`VDOT_TOLERANCE` times max(1, max |V̇|) for rounding.

    ``premises``: {name: {"holds", "detail"}} for each of :data:`PREMISES`
    (see :func:`premises`); ``theorem_conditions_hold``: every one holds,
    so the theorem applies to this run: V̇ ≤ 0 and the certified bound
    follow. ``guarantee_observed`` / ``guarantee_detail``: whether the run
    kept the promise (:func:`guarantee`). ``barrier_domain_samples`` /
    ``barrier_domain_first_time``: :func:`barrier_domain`.
    """
    if result.Ke is None or result.Vdot is None:
        raise ValueError("the theorem check needs the run's analysis ports logged")
    ratio = true_chi_ratio(plant, true_arm, trajectory, gains, result)
    betas = batched.betas(gains, result.Ke)
    bound = lyapunov_rate_bound(gains, result.r, result.e, result.Ke)
    slack = VDOT_TOLERANCE * max(1.0, float(np.max(np.abs(result.Vdot))))
    held = premises(
        result, plant, trajectory, gains, true_arm, design, conditions, ratio, betas
    )
    observed, detail = guarantee(result, design, true_arm, conditions.accuracy)
    count, first = barrier_domain(result, design, conditions.sample_period)
    return {
        "chi_bound_holds": bool(np.all(ratio <= 1.0)),
        "worst_chi_ratio": float(np.max(ratio)),
        "beta_min": float(np.min(betas)),
        "vdot_bound_holds": bool(np.all(result.Vdot <= bound + slack)),
        "theorem_conditions_hold": all(p["holds"] is True for p in held.values()),
        "premises": held,
        "guarantee_observed": observed,
        "guarantee_detail": detail,
        "barrier_domain_samples": count,
        "barrier_domain_first_time": first,
    }


def true_chi_ratio(
    plant: MultibodyPlant,
    true_arm: Sequence[tuple[float, Context]],
    trajectory: DesiredTrajectory,
    gains: ControlGains,
    result: SimulationResult,
) -> np.ndarray:
    """:func:`blf_drake.analysis.chi_bound.chi_ratio` at each sample, with χ from the
    context of ``true_arm`` in force at the sample's time (0 where e = r = 0;
    empty ``true_arm``: the plant's default parameters throughout), computed
    for all samples of a segment at once
    (:func:`blf_drake.analysis.batched.chi_ratios`).
    """
    ratio = np.zeros(len(result.t))
    if len(result.t) == 0:
        return ratio
    qd, qd_dot, qd_ddot = sample_trajectory(trajectory, result.t)
    dynamics = BatchedInverseDynamics(plant)
    starts = np.array([t for t, _ in true_arm[1:]])
    # Samples at exactly t_k > 0 were logged before the change at t_k.
    segment = np.searchsorted(starts, result.t, side="left")
    for k in range(max(1, len(true_arm))):
        rows = segment == k
        if not np.any(rows):
            continue
        if true_arm:
            dynamics.SetParameters(true_arm[k][1])
        ratio[rows] = batched.chi_ratios(
            dynamics,
            gains,
            result.q[rows],
            result.v[rows],
            qd[rows],
            qd_dot[rows],
            qd_ddot[rows],
        )
    return ratio


def run_metrics(result: SimulationResult, Delta: np.ndarray) -> dict:
    """The metrics of a run that need no controller model, keyed as in
    :data:`REPORT_KEYS` (all but ``certified_e_bound`` and
    ``gain_condition_holds``).

    ``rms_e`` is √(mean of e_i²) over the logged samples, per joint (over the
    part that ran, for a run stopped early). ``max_abs_e_over_delta`` is
    over the logged samples and, for a run stopped at the barrier, the step
    that stopped it (``result.crossing``, between two samples). The run
    must have logged at least its initial sample (every run that started
    does: the loggers publish at t = 0).
    """
    if len(result.t) == 0:
        raise ValueError("the run has no logged samples (was it logged?)")
    e = tracking_error_of(result)
    ratio = np.abs(e) / Delta
    largest = ratio.max(axis=0)
    if result.crossing is not None:  # the step that stopped the run, unlogged
        largest = np.fmax(largest, result.crossing["abs_e_over_delta"])
    return {
        "max_abs_e_over_delta": largest.tolist(),
        "violated": result.first_violation_time is not None
        or bool(np.any(ratio >= 1.0)),
        "first_violation_time": result.first_violation_time,
        "final_abs_e": np.abs(e[-1]).tolist(),
        "rms_e": np.sqrt(np.mean(e**2, axis=0)).tolist(),
        "max_abs_tau": np.abs(result.tau).max(axis=0).tolist(),
        "theta_hat_final": result.theta_hat[-1].tolist(),
        "V_initial": result.V_initial,
        "V_final": None if result.V is None else float(result.V[-1]),
        "max_Vdot": None if result.Vdot is None else float(result.Vdot.max()),
        "steps": int(result.steps),
        "wall_time_s": float(result.wall_time_s),
        "status": result.status,
        "message": result.message,
    }


def _in_contract_order(report: dict) -> dict:
    return {key: report[key] for key in REPORT_KEYS}


def design_report(
    result: SimulationResult, design: GainDesign, gains: ControlGains
) -> dict:
    """The metrics of one run, keyed as in :data:`REPORT_KEYS`.

    See :func:`run_metrics`; ``certified_e_bound`` is the design's bound from
    V(0), ``gain_condition_holds`` the theorem's gain condition.
    """
    report = run_metrics(result, design.Delta)
    bound = design.certified_bound(result.V_initial)
    report["certified_e_bound"] = None if bound is None else bound.tolist()
    report["gain_condition_holds"] = gain_condition_holds(design, gains)
    return _in_contract_order(report)


def baseline_report(result: SimulationResult) -> dict:
    """The metrics of a baseline's run, keyed as in :data:`REPORT_KEYS`.

    A baseline has no certified bound and no gain condition of the theorem:
    ``certified_e_bound`` and ``gain_condition_holds`` are None. ``V_*``
    and ``max_Vdot`` are those of the baseline's own Lyapunov function where
    it has one (Slotine–Li), else None; ``theta_hat_final`` is its estimate,
    or the constant θ of its model.
    """
    report = run_metrics(result, result.Delta)
    report["certified_e_bound"] = None
    report["gain_condition_holds"] = None
    return _in_contract_order(report)
