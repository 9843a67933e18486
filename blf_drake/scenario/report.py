"""The JSON report of a run: metrics, the theorem checked on it, notes."""

from blf_drake import limits
from blf_drake.analysis import baseline_report, design_report, theorem_check
from blf_drake.scenario.prepared import PreparedScenario
from blf_drake.simulation import SimulationResult


def _report_baseline(prepared: PreparedScenario, result: SimulationResult) -> dict:
    report = baseline_report(result)
    notes = (
        prepared.notes.get(result.design, ""),
        _sampling_note(prepared, False),
        _faults_note(prepared, result.V is not None),
        _true_arm_note(prepared, result, result.V is not None),
    )
    report["message"] = "; ".join(m for m in (report["message"], *notes) if m)
    return report


def _sampling_note(prepared: PreparedScenario, theorem: bool) -> str:
    if prepared.sample_period <= 0:
        return ""
    note = f"controller sampled every {prepared.sample_period:g} s (zero-order hold)"
    if theorem:
        note += ": the theorem is for the continuous-time law and does not cover it"
    return note


def _faults_note(prepared: PreparedScenario, lyapunov: bool = True) -> str:
    f = prepared.faults
    if not f.active:
        return ""
    parts = []
    if f.torque_limit:
        parts.append(f"torque limits {list(f.torque_limit)} N·m")
    if f.noisy:
        parts.append(
            f"measurement noise σ_q = {f.noise_q:g}, σ_v = {f.noise_v:g} "
            f"(seed {f.noise_seed})"
        )
    note = "faults: " + ", ".join(parts)
    if lyapunov:
        note += "; V and V̇ along the true state with the applied τ"
    return note


def _true_arm_note(
    prepared: PreparedScenario, result: SimulationResult, lyapunov: bool = True
) -> str:
    arm = prepared.true_arm
    if arm.nominal:
        return ""
    parts = []
    if arm.theta_scale:
        parts.append(f"parameters x {list(arm.theta_scale)}")
    if arm.payload_mass > 0:
        parts.append(
            f"payload {arm.payload_mass:g} kg at {list(arm.payload_position)} on the "
            f"last link from t = {arm.payload_time:g} s"
        )
    note = "true arm: " + ", ".join(parts)
    if lyapunov:
        note += "; V, V̇, θ̃ and χ of the true arm"
    for change in result.plant_changes:
        if change["V_before"] is not None and lyapunov:
            note += (
                f"; V jumps from {change['V_before']:.6g} to "
                f"{change['V_after']:.6g} at t = {change['time']:g} s, so the "
                "certified bound from V(0) covers the run only up to then"
            )
    return note


def report_design(prepared: PreparedScenario, result: SimulationResult) -> dict:
    """The JSON report of one run: metrics, and the theorem checked on it.

    Where the theorem's conditions did not hold on the run, the message says
    so plainly: V̇ ≤ 0 and the certified bound are then not guaranteed.
    A baseline's report has the same keys, with ``certified_e_bound`` and
    ``gain_condition_holds`` None (no such certificate). Every report has
    ``peak_tau_over_effort_limit``: max |τ_i| over the model's effort limit
    of joint i (None where the model gives none).
    """
    if result.design in prepared.baselines:
        report = _report_baseline(prepared, result)
    else:
        report = _report_gain_design(prepared, result)
    report["peak_tau_over_effort_limit"] = (
        [None] * len(report["max_abs_tau"])
        if prepared.plant is None
        else limits.peak_over_effort_limit(prepared.plant, report["max_abs_tau"])
    )
    exceeded = [
        i + 1
        for i, x in enumerate(report["peak_tau_over_effort_limit"])
        if x is not None and x > 1.0
    ]
    if exceeded:
        note = f"peak torque exceeds the model's effort limit on joint {exceeded}"
        report["message"] = "; ".join(m for m in (report["message"], note) if m)
    return report


def _report_gain_design(prepared: PreparedScenario, result: SimulationResult) -> dict:
    report = design_report(result, prepared.designs[result.design], prepared.gains)
    notes = (
        _sampling_note(prepared, True),
        _faults_note(prepared),
        _true_arm_note(prepared, result),
    )
    report["message"] = "; ".join(m for m in (report["message"], *notes) if m)
    if result.Vdot is None or prepared.plant is None:
        return report
    # χ of the arm simulated: the true parameters in force at each sample.
    segments = [] if prepared.true_arm.nominal else prepared.true_segments()
    check = theorem_check(
        result, prepared.plant, prepared.trajectory, prepared.gains, segments
    )
    report.update(check)
    problems = []
    if not check["chi_bound_holds"]:
        problems.append(
            f"|chi| exceeded rho1 |e| + rho2 |r| (worst ratio "
            f"{check['worst_chi_ratio']:.3g})"
        )
    if check["beta_min"] <= 0.0:
        problems.append(f"beta fell to {check['beta_min']:.3g} <= 0")
    if problems:
        note = "theorem conditions not met on this run: " + "; ".join(problems)
        note += ", so V̇ <= 0 and the certified bound are not guaranteed"
        report["message"] = "; ".join(m for m in (report["message"], note) if m)
    return report
