"""The JSON report of a run: metrics, the theorem checked on it, notes."""

from blf_drake.analysis.metrics import (
    RunConditions,
    baseline_report,
    design_report,
    theorem_check,
)
from blf_drake.formatting import seconds
from blf_drake.law.barriers import BARRIER_CAP_MARGIN
from blf_drake.model import limits
from blf_drake.scenario.build import build_loop
from blf_drake.scenario.initial_estimate import parameter_terms
from blf_drake.scenario.prepared import PreparedScenario
from blf_drake.scenario.uncertainty import certify_scenario
from blf_drake.systems.diagram import MakeRegressor
from blf_drake.systems.integrators import LOG_PERIOD
from blf_drake.systems.interval_solver import IntervalSolver
from blf_drake.systems.simulation import SimulationResult


def _report_baseline(prepared: PreparedScenario, result: SimulationResult) -> dict:
    report = baseline_report(result)
    # The premises listed are the paper theorem's; a baseline's guarantee (if
    # any) rests on others, so none is stated for it.
    report["premises"] = None
    notes = (
        prepared.notes.get(result.design, ""),
        _sampling_note(prepared),
        _faults_note(prepared, result.V is not None),
        _true_arm_note(prepared, result, result.V is not None),
    )
    report["message"] = "; ".join(m for m in (report["message"], *notes) if m)
    return report


def _sampling_note(prepared: PreparedScenario) -> str:
    if prepared.sample_period <= 0:
        return ""
    return f"controller sampled every {prepared.sample_period:g} s (zero-order hold)"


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

    A paper design's report has ``premises`` (each of the theorem's premises
    as it held on the run, :func:`blf_drake.analysis.metrics.premises`),
    ``theorem_conditions_hold`` (all of them held), ``guarantee_observed``
    and ``guarantee_detail`` (whether the run kept the promise), and
    ``barrier_domain_samples`` / ``barrier_domain_first_time`` (where the
    measured error reached the barrier's cap); the message names each
    premise that failed: V̇ ≤ 0 and the certified bound are then not
    guaranteed. A baseline's report has the same contract keys, with
    ``certified_e_bound`` and ``gain_condition_holds`` None (no such
    certificate) and ``premises`` None (the premises are the paper
    theorem's). Every report has ``peak_tau_over_effort_limit``: max |τ_i|
    over the model's effort limit of joint i (None where the model gives
    none), and ``a_priori_e_bound``: the bound on |e_i| certified before any
    run over the scenario's ``uncertainty:`` set
    (:mod:`blf_drake.analysis.certificate`; None without that section, for
    const and for the baselines). A paper design's report also has
    ``V0_parameter_term``: V(0)'s ½ θ̃ᵀΓ⁻¹θ̃ of the true arm for θ̂(0) as the
    run started (``identified`` or ``scaled``), = 0 (``zero``) and = the
    nominal θ (``nominal``): what identifying bought.
    """
    if result.design in prepared.baselines:
        report = _report_baseline(prepared, result)
    else:
        report = _report_gain_design(prepared, result)
    certificates = certify_scenario(prepared)
    certificate = (certificates or {}).get(result.design)
    report["a_priori_e_bound"] = (
        None
        if certificate is None or certificate.e_bound is None
        else certificate.e_bound.tolist()
    )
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
    design = prepared.designs[result.design]
    report = design_report(result, design, prepared.gains)
    notes = (
        _sampling_note(prepared),
        _faults_note(prepared),
        _true_arm_note(prepared, result),
    )
    report["message"] = "; ".join(m for m in (report["message"], *notes) if m)
    if result.Vdot is None or prepared.plant is None:
        return report
    report["V0_parameter_term"] = _parameter_terms(prepared)
    # χ of the arm simulated: the true parameters in force at each sample.
    segments = [] if prepared.true_arm.nominal else prepared.true_segments()
    conditions = RunConditions(
        regressor=MakeRegressor(prepared.plant, prepared.scenario.regressor),
        regressor_name=prepared.scenario.regressor,
        faults=prepared.faults,
        sample_period=prepared.sample_period,
        accuracy=prepared.integrator.accuracy,
        reference=lambda: _interval_solver(prepared, result),
    )
    check = theorem_check(
        result,
        prepared.plant,
        prepared.trajectory,
        prepared.gains,
        segments,
        design=design,
        conditions=conditions,
    )
    report.update(check)
    notes = []
    failed = [
        f"{name}: {p['detail']}"
        for name, p in check["premises"].items()
        # A bound at the cap (the tables say so under them) leaves V̇ ≤ 0
        # to the others: it is the bound that is lost, not the rate.
        if p["holds"] is False and name != "certificate_margin"
    ]
    if failed:
        notes.append(
            "theorem conditions not met on this run: "
            + "; ".join(failed)
            + ", so V̇ <= 0 and the certified bound are not guaranteed"
        )
    if not check["guarantee_observed"]:
        notes.append(f"guarantee not observed: {check['guarantee_detail']}")
    if check["barrier_domain_samples"]:
        notes.append(
            f"the measured error reached the barrier's cap "
            f"(1 − {BARRIER_CAP_MARGIN:g}) Δ at {check['barrier_domain_samples']} "
            f"samples (of the {len(result.t)} logged and the integrator's steps "
            f"between them; first at t = "
            f"{seconds(check['barrier_domain_first_time'])} s): the gain was held there"
        )
    report["message"] = "; ".join(m for m in (report["message"], *notes) if m)
    return report


def _interval_solver(
    prepared: PreparedScenario, result: SimulationResult
) -> IntervalSolver:
    """The run's loop without loggers, to solve log intervals of ``result``
    again (``accurate_solution``): its Yd table the run's, steps of at most
    the run's (and the log period)."""
    end = max(float(result.t[-1]), (result.crossing or {}).get("time", 0.0))
    loop = build_loop(
        prepared,
        result.design,
        desired_regressor=prepared.desired_regressor(end),
        log_period=None,
    )
    return IntervalSolver(
        loop,
        prepared.true_arm.changes(),
        max_step_size=min(prepared.integrator.max_step_size, LOG_PERIOD),
    )


def _parameter_terms(prepared: PreparedScenario) -> dict[str, float]:
    """V(0)'s parameter term ½ θ̃ᵀΓ⁻¹θ̃ of the true arm for θ̂(0) = the run's
    (``identified`` or ``scaled``), 0 and the nominal θ
    (:func:`blf_drake.scenario.initial_estimate.parameter_terms`)."""
    plant = prepared.plant
    return parameter_terms(
        MakeRegressor(plant, prepared.scenario.regressor),
        prepared.true_segments()[0][1],
        plant.CreateDefaultContext(),
        prepared.theta_hat0,
        prepared.gains.Gamma,
        prepared.identified is not None,
    )
