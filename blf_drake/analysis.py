"""Metrics and certificates of a run: what the comparison table reports.

The certified bound comes from V(0) alone (see :mod:`blf_drake.barriers`):
it holds wherever V never grows, i.e. where the theorem's conditions hold.
Everything else is read off the logged time series (1 ms or finer).
"""

from __future__ import annotations

import numpy as np

from blf_drake.barriers import GainDesign
from blf_drake.control_law import ControlGains, gain_condition_margin
from blf_drake.simulation import SimulationResult

#: The keys of a design's entry in the JSON report (a contract).
REPORT_KEYS = (
    "max_abs_e_over_delta",
    "violated",
    "first_violation_time",
    "final_abs_e",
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


def gain_condition_holds(design: GainDesign, gains: ControlGains) -> bool:
    """λmin(Ke(0) α) > 1/(4 kn): the theorem's gain condition at e = 0.

    For the barrier designs Ke grows with |e|, so it then holds everywhere.
    """
    return gain_condition_margin(gains, design.gain_at_zero()) > 0.0


def tracking_error_of(result: SimulationResult) -> np.ndarray:
    """e = qd − q at the logged samples."""
    return result.qd - result.q


def design_report(
    result: SimulationResult, design: GainDesign, gains: ControlGains
) -> dict:
    """The metrics of one run, keyed as in :data:`REPORT_KEYS`.

    The run must have logged at least its initial sample (every run that
    started does: the loggers publish at t = 0).
    """
    if len(result.t) == 0:
        raise ValueError("the run has no logged samples (was it logged?)")
    e = tracking_error_of(result)
    ratio = np.abs(e) / design.Delta
    bound = design.certified_bound(result.V_initial)
    return {
        "max_abs_e_over_delta": ratio.max(axis=0).tolist(),
        "violated": result.first_violation_time is not None
        or bool(np.any(ratio >= 1.0)),
        "first_violation_time": result.first_violation_time,
        "final_abs_e": np.abs(e[-1]).tolist(),
        "max_abs_tau": np.abs(result.tau).max(axis=0).tolist(),
        "theta_hat_final": result.theta_hat[-1].tolist(),
        "V_initial": result.V_initial,
        "V_final": None if result.V is None else float(result.V[-1]),
        "max_Vdot": None if result.Vdot is None else float(result.Vdot.max()),
        "certified_e_bound": None if bound is None else bound.tolist(),
        "gain_condition_holds": gain_condition_holds(design, gains),
        "steps": int(result.steps),
        "wall_time_s": float(result.wall_time_s),
        "status": result.status,
        "message": result.message,
    }
