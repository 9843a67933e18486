"""The theorem's premises as they held on a run, and whether the run kept
what the theorem promises.

The paper's theorem assumes ‖χ‖ ≤ ρ1‖e‖ + ρ2‖r‖ (eq. (17)), the gain
condition λmin(Ke α) > 1/(4 kn) (β > 0, eq. (32)), and, implicitly, an
unsaturated torque, exact state measurement, the continuous-time law, an
exact solution of the closed loop and a true arm inside the regressor's
model class. :func:`premises` states each (:data:`PREMISES`) from a run's
logs and :class:`RunConditions`; :func:`guarantee` checks the promise
(bounds, V non-increasing, the certified bound); :func:`barrier_domain`
counts the samples whose measured error was at or past the barrier gain's
cap.
"""

from __future__ import annotations

import dataclasses
import typing
from collections.abc import Sequence

import numpy as np
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.framework import Context

from blf_drake.analysis.solution import solution_accuracy
from blf_drake.formatting import seconds
from blf_drake.law.barriers import BARRIER_CAP_MARGIN, GainDesign
from blf_drake.law.control_law import ControlGains
from blf_drake.model.dynamics import inverse_dynamics
from blf_drake.model.trajectories import DesiredTrajectory
from blf_drake.model.true_arm import segment_index
from blf_drake.systems.faults import Faults
from blf_drake.systems.simulation import SimulationResult

#: Largest ‖Y θ_true − ID‖ / max ‖ID‖ over the states checked for which the
#: true arm counts as inside the regressor's model class (the exact
#: regressors reach 1e-15; a structure the class lacks shows at 1e-3 and up).
MODEL_CLASS_RTOL = 1e-8


#: How many logged states (spread over the run) the model class is checked at,
#: besides the first sample after each change of the true arm.
MODEL_CLASS_SAMPLES = 9


#: How many ulps of the state's scale the e and r the law read may differ
#: from the true state's with ``exact_measurement`` still holding
#: (:func:`measured_exactly`).
MEASUREMENT_ULPS = 4


#: The premises of the theorem, in the order a report lists them.
PREMISES = (
    "chi_bound",
    "gain_condition",
    "unsaturated_torque",
    "exact_measurement",
    "continuous_time_control",
    "accurate_solution",
    "model_class",
    "certificate_margin",
)

#: How a table names a failed premise (the report's names, shortened so
#: that a 7-dof table stays within 100 columns; unknown ones as they are).
PREMISE_WORDS = {
    "chi_bound": "χ bound",
    "gain_condition": "β > 0",
    "unsaturated_torque": "τ limit",
    "exact_measurement": "noise",
    "continuous_time_control": "sampled",
    "accurate_solution": "solver",
    "model_class": "model",
    "certificate_margin": "margin",
}


@dataclasses.dataclass(frozen=True)
class RunConditions:
    """What a run was subject to beyond its logs: the premises not read off
    the samples (:func:`theorem_check`).

    ``regressor`` is the controller's Y (``calc``, ``parameters``), named
    ``regressor_name``; ``faults`` its noise and torque limits;
    ``sample_period`` > 0 a sampled controller; ``accuracy`` the
    integrator's (the scenario's ``simulator.accuracy``); ``reference``
    makes the :class:`~blf_drake.systems.interval_solver.IntervalSolver` of
    the run's loop, for the log intervals ``accurate_solution`` solves again
    (None: those leave it undecided).
    """

    regressor: typing.Any
    regressor_name: str = ""
    faults: Faults = dataclasses.field(default_factory=Faults)
    sample_period: float = 0.0
    accuracy: float = 1e-6
    reference: typing.Callable[[], typing.Any] | None = None


def when_text(t: np.ndarray, mask: np.ndarray) -> str:
    """E.g. ``12 of 5001 samples (first at t = 0.213 s)``."""
    return (
        f"{int(np.count_nonzero(mask))} of {len(mask)} samples "
        f"(first at t = {seconds(t[np.argmax(mask)])} s)"
    )


def premises(
    result: SimulationResult,
    plant: MultibodyPlant,
    trajectory: DesiredTrajectory,
    gains: ControlGains,
    true_arm: Sequence[tuple[float, Context]],
    design: GainDesign,
    conditions: RunConditions,
    chi_ratios: np.ndarray,
    betas: np.ndarray,
) -> dict[str, dict]:
    """Each premise of the theorem as it held on the run: {name: {"holds":
    bool, or None where the logs cannot decide it, "detail": str}}.

    - ``chi_bound``: ‖χ‖ ≤ ρ1‖e‖ + ρ2‖r‖ at every sample (``chi_ratios``).
    - ``gain_condition``: β > 0 at every sample, i.e. λmin(Ke α) > 1/(4 kn)
      with Ke as the law used it (``betas``).
    - ``unsaturated_torque``: no sample clipped by a torque limit. The
      logged τ is the one applied, sat(τ): Drake's ``Saturation`` gives
      exactly ±limit_i where the commanded |τ_i| exceeded limit_i.
    - ``exact_measurement``: no measurement noise, or one below the state's
      rounding (:func:`measured_exactly`).
    - ``continuous_time_control``: no sample period.
    - ``accurate_solution``:
      :func:`blf_drake.analysis.solution.solution_accuracy`; None under
      noise the law felt or sampling, where V̇ (or V) jumps at every sample
      of the noise or of the controller and the log holds one side of each
      jump only.
    - ``model_class``: :func:`model_class_residual` at most
      :data:`MODEL_CLASS_RTOL`.
    - ``certificate_margin``: :func:`certificate_margin`.
    """
    t, N = result.t, len(result.t)
    faults = conditions.faults
    worst = f"worst ratio {np.max(chi_ratios):.3g}"
    chi_bad = chi_ratios > 1.0
    chi = (
        _premise(False, f"‖χ‖ > ρ1‖e‖ + ρ2‖r‖ at {when_text(t, chi_bad)}, {worst}")
        if np.any(chi_bad)
        else _premise(True, f"‖χ‖ ≤ ρ1‖e‖ + ρ2‖r‖ at all {N} samples ({worst})")
    )
    quarter = f"1/(4 kn) = {1.0 / (4.0 * gains.kn):.3g}"
    beta_bad = betas <= 0.0
    gain = (
        _premise(
            False,
            f"β ≤ 0 at {when_text(t, beta_bad)}, least {np.min(betas):.3g}: "
            f"λmin(Ke α) ≤ {quarter}",
        )
        if np.any(beta_bad)
        else _premise(
            True,
            f"β ≥ {np.min(betas):.3g} > 0 at all {N} samples: λmin(Ke α) > {quarter}",
        )
    )
    torque = _premise(True, "no torque limit")
    if faults.torque_limit:
        limit = np.asarray(faults.torque_limit, dtype=float)
        clipped = np.abs(result.tau) >= limit
        any_clipped = np.any(clipped, axis=1)
        per_joint = ", ".join(
            f"joint {i + 1}: {n}"
            for i, n in enumerate(clipped.sum(axis=0).tolist())
            if n
        )
        torque = (
            _premise(
                False,
                f"{when_text(t, any_clipped)} clipped by the torque limits "
                f"{limit.tolist()} N·m ({per_joint})",
            )
            if np.any(any_clipped)
            else _premise(
                True,
                f"no sample reached the torque limits {limit.tolist()} N·m "
                f"(peak |τ_i|/limit_i {np.max(np.abs(result.tau) / limit):.3g})",
            )
        )
    measurement = _premise(True, "the controller read the true state")
    exact = not faults.noisy
    if faults.noisy:
        exact, measurement = measured_exactly(result, gains, faults)
    continuous = _premise(True, "τ computed from the state at every instant")
    if conditions.sample_period > 0:
        continuous = _premise(
            False,
            f"τ computed every {conditions.sample_period:g} s and held (zero-order "
            "hold), θ̂ updated at those samples",
        )
    if conditions.sample_period > 0 or not exact:
        jumps = "V jumps at every controller sample"
        if not exact:
            jumps = "V̇ jumps at every noise sample"
        accurate = _premise(
            None, f"not decided: {jumps} and the log holds one side of each jump"
        )
    else:
        accurate = _premise(
            *solution_accuracy(result, design, true_arm, conditions.reference)
        )
    residual, t_worst, count = model_class_residual(
        plant, conditions.regressor, true_arm, trajectory, result
    )
    name = f" '{conditions.regressor_name}'" if conditions.regressor_name else ""
    model = (
        _premise(
            True,
            f"Y θ_true equals the true arm's inverse dynamics to {residual:.2g} "
            f"(relative) at {count} logged states",
        )
        if residual <= MODEL_CLASS_RTOL
        else _premise(
            False,
            f"Y θ_true is off the true arm's inverse dynamics by {residual:.3g} "
            f"(relative, at t = {seconds(t_worst)} s): the arm simulated is outside "
            f"the model class of the regressor{name}",
        )
    )
    return {
        "chi_bound": chi,
        "gain_condition": gain,
        "unsaturated_torque": torque,
        "exact_measurement": measurement,
        "continuous_time_control": continuous,
        "accurate_solution": accurate,
        "model_class": model,
        "certificate_margin": certificate_margin(result, design),
    }


def measured_exactly(
    result: SimulationResult, gains: ControlGains, faults: Faults
) -> tuple[bool, dict]:
    """(whether the noise left the law's input exact, the premise
    ``exact_measurement``) for a run under measurement noise.

    Exact where the e and r the controller read (its logged ports) are the
    true state's, qd − q and qd' − v + α e, to within
    :data:`MEASUREMENT_ULPS` ε max(1, |x|) at every sample (ε the double's
    2.2e-16, |x| the largest |q_i|, |v_i|, |qd_i|, |qd'_i| of the run): a
    noise below the state's rounding (σ = 1e-20) changes nothing the law
    computes from. Without those ports logged, not exact.
    """
    detail = (
        f"measurement noise σ_q = {faults.noise_q:g}, σ_v = {faults.noise_v:g}"
        f", a new sample every {faults.noise_period:g} s (seed "
        f"{faults.noise_seed})"
    )
    if result.e is None or result.r is None or len(result.e) != len(result.t):
        return False, _premise(
            False, detail + ": what the controller read was not logged"
        )
    e = result.qd - result.q
    r = result.qd_dot - result.v + gains.alpha * e
    scale = max(
        1.0,
        *(float(np.max(np.abs(x), initial=0.0)) for x in (result.q, result.v)),
        *(float(np.max(np.abs(x), initial=0.0)) for x in (result.qd, result.qd_dot)),
    )
    threshold = MEASUREMENT_ULPS * np.finfo(float).eps * scale
    offsets = {
        name: float(np.max(np.abs(read - true), initial=0.0))
        for name, read, true in (("e", result.e, e), ("r", result.r, r))
    }
    within = (
        f"{MEASUREMENT_ULPS} ε × max(1, |x|) = {threshold:.3g}, the rounding of "
        "the state"
    )
    if all(offset <= threshold for offset in offsets.values()):
        largest = max(offsets.values())
        return True, _premise(
            True,
            detail + f": the e and r the controller read differ from the true "
            f"state's by at most {largest:.3g}, within {within}",
        )
    off = " and ".join(
        f"{name} off by up to {offset:.3g}"
        for name, offset in offsets.items()
        if offset > threshold
    )
    return False, _premise(
        False, detail + f": the controller read {off} (more than {within})"
    )


def certificate_margin(result: SimulationResult, design: GainDesign) -> dict:
    """Whether the bound V(0) certifies stays short of the barrier gain's cap
    (1 − :data:`~blf_drake.law.barriers.BARRIER_CAP_MARGIN`) Δ_i, where the
    implemented law holds its gain: a bound at the cap claims nothing the law
    can keep in floating point."""
    bound = (
        None if result.V_initial is None else design.certified_bound(result.V_initial)
    )
    if bound is None:
        return _premise(True, "no bound on e certified (constant gain): none to keep")
    ratio = np.asarray(bound) / design.Delta
    at_cap = np.flatnonzero(ratio >= 1.0 - BARRIER_CAP_MARGIN)
    if at_cap.size:
        joints = ", ".join(str(i + 1) for i in at_cap)
        return _premise(
            False,
            f"the bound V(0) = {result.V_initial:.4g} certifies reaches the gain's "
            f"cap (1 − {BARRIER_CAP_MARGIN:g}) Δ_i on joint {joints} (up to "
            f"{np.max(ratio):.7f} Δ_i), where the law holds its gain: a larger k, "
            "θ̂(0) nearer θ or a larger Γ would leave a margin",
        )
    worst = int(np.argmax(ratio))
    return _premise(
        True,
        f"the bound V(0) certifies leaves {1.0 - ratio[worst]:.3g} Δ_i on joint "
        f"{worst + 1} (its least margin) before the gain's cap",
    )


def _premise(holds: bool | None, detail: str) -> dict:
    return {"holds": None if holds is None else bool(holds), "detail": detail}


def sample_segments(
    result: SimulationResult, true_arm: Sequence[tuple[float, Context]]
) -> np.ndarray:
    """The index of the true arm's segment in force at each sample."""
    if len(true_arm) <= 1:
        return np.zeros(len(result.t), dtype=int)
    return segment_index(result.t, true_arm)


def inside_domain(result: SimulationResult, design: GainDesign) -> np.ndarray:
    """Samples where V is defined: true |e_i| < Δ_i for a barrier design
    (past it the barrier term is not), every sample for ``const``."""
    if not design.constrains_error:
        return np.ones(len(result.t), dtype=bool)
    return np.all(np.abs(result.qd - result.q) < design.Delta, axis=1)


def lyapunov_tolerance(accuracy: float, V0: float) -> float:
    """accuracy × max(1, |V(0)|): how much V may rise between two samples
    beyond what its logged rate allows before the rise counts.

    The integrator keeps each step's error to ``accuracy`` relative to the
    state (absolute below 1); V carries it at its own scale, V(0) (V's
    largest value where the theorem holds)."""
    return accuracy * max(1.0, abs(V0))


def model_class_residual(
    plant: MultibodyPlant,
    regressor,
    true_arm: Sequence[tuple[float, Context]],
    trajectory: DesiredTrajectory,
    result: SimulationResult,
) -> tuple[float, float, int]:
    """(max ‖Y θ_true − ID‖ / max ‖ID‖, the time of the worst, how many
    states) at :data:`MODEL_CLASS_SAMPLES` logged states spread over the run
    and the first one after each change of the true arm.

    At each state (q, v) and vd = qd''(t), Y = regressor.calc(q, v, vd) and
    θ_true = regressor.parameters(context in force); ID is Drake's
    ``CalcInverseDynamics`` with the force elements (gravity, damping) of
    that context (:func:`blf_drake.model.dynamics.inverse_dynamics`).
    """
    N = len(result.t)
    contexts = [c for _, c in true_arm] or [plant.CreateDefaultContext()]
    segment = sample_segments(result, true_arm)
    rows = set(np.linspace(0, N - 1, min(N, MODEL_CLASS_SAMPLES)).astype(int))
    rows |= {int(np.argmax(segment == k)) for k in np.unique(segment)}
    rows = sorted(rows)
    thetas = [regressor.parameters(c) for c in contexts]
    errors, scale = [], 0.0
    for k in rows:
        context = contexts[segment[k]]
        vd = trajectory.Eval(result.t[k])[2]
        ID = inverse_dynamics(plant, context, result.q[k], result.v[k], vd)
        Y = regressor.calc(result.q[k], result.v[k], vd)
        errors.append(float(np.linalg.norm(Y @ thetas[segment[k]] - ID)))
        scale = max(scale, float(np.linalg.norm(ID)))
    worst = int(np.argmax(errors))
    residual = errors[worst] / scale if scale > 0 else errors[worst]
    return residual, float(result.t[rows[worst]]), len(rows)
