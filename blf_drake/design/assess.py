"""One design's gains judged the way the designer judges them.

:func:`assess` gives, for one barrier design of a prepared scenario: the
theorem's conditions with their margins (:class:`Condition`), β of eq. (32)
at e = 0 (Ke only grows with |e|, so β(t) ≥ this along any run), the rates
and steps of the loop linearized at e = 0 (:mod:`blf_drake.design.linearization`),
the largest V(0) over the initial errors the runs start from, the bound on
|e_i| it certifies (:meth:`blf_drake.law.barriers.GainDesign.certified_bound`),
the torque the law needs against the model's effort limits, and how near Δ
the errors get while θ̂(0) misses the trajectory's torque
(:class:`blf_drake.design.load.Load`).
"""

from __future__ import annotations

import dataclasses
import itertools
import math

import numpy as np

from blf_drake.analysis.chi_bound import chi_ratio
from blf_drake.design import linearization
from blf_drake.design.linearization import LoopSamples
from blf_drake.design.load import (
    initial_errors,
    initial_estimates,
    load_of,
    peak_error,
)
from blf_drake.law.barriers import GainDesign
from blf_drake.law.control_law import (
    beta,
    control_torque,
    gain_condition_margin,
    robust_gain,
)
from blf_drake.model import limits
from blf_drake.model.dynamics import mass_matrix
from blf_drake.scenario import PreparedScenario

DEFAULT_MARGIN = 0.2


@dataclasses.dataclass(frozen=True)
class Condition:
    """One condition on a design: its value, what it must be, whether it holds.

    ``theorem``: a premise of the paper's theorem (the others are the
    design's own requirements or checks).
    """

    value: float
    required: str
    holds: bool
    theorem: bool
    meaning: str


@dataclasses.dataclass
class Assessment:
    """One design's gains judged by the loop model and the theorem.

    Rates in 1/s, steps and periods in s, torques in the joints' units.
    ``gains`` has the controller keys of a scenario (its ``designs`` holding
    this design only).
    """

    design: str
    gains: dict
    Ke0: np.ndarray
    robust_gain: float
    beta: float
    conditions: dict[str, Condition]
    #: The nominal arm's linearization under the law (the design's objective).
    fastest_rate: float
    #: The law's blocks alone (C and χ left out).
    model_rate: float
    #: Cauchy's bound for every arm with this M whose χ satisfies eq. (17).
    fastest_rate_bound: float
    rk2_max_step: float
    predicted_sample_period: float
    #: 2 λmin(M)/(Kr + kn ρ1² + ρ2), the paper scenario's measured rule.
    sample_period_rule: float
    V0: float
    V0_parts: dict[str, float]
    certified_e_bound: np.ndarray
    trajectory_torque: np.ndarray
    initial_torque: np.ndarray
    predicted_peak_torque: np.ndarray
    effort_limit: np.ndarray
    #: Per joint, the estimated largest |e_i|/Δ_i (:func:`peak_error`).
    peak_error: np.ndarray

    @property
    def conditions_hold(self) -> bool:
        """Whether every premise of the theorem holds (see :class:`Condition`)."""
        return all(c.holds for c in self.conditions.values() if c.theorem)

    @property
    def failed_conditions(self) -> list[str]:
        """Every condition of the designer's that fails, the theorem's or not."""
        return [name for name, c in self.conditions.items() if not c.holds]


def initial_lyapunov(
    prepared: PreparedScenario, design: GainDesign, samples: LoopSamples
) -> dict:
    """The largest V(0) over the initial errors and θ̂(0) the runs start from.

    V(0) = ½ r0ᵀ M(q0) r0 + barrier term + ½ θ̃ᵀ Γ⁻¹ θ̃ (eq. 25 or 34), with
    r0 = qd'(0) − v0 + α e0 and θ̃ = θ − θ̂(0), θ of the nominal arm, θ̂(0)
    the scenario's scale × θ (or the sweep's range) or its identification.
    Each term is largest at a corner of the box of e0 (convex in e0 for M
    fixed; M(q0) is taken at the corner), and the θ̃ term at an end of the
    range of s.
    """
    plant = prepared.plant
    context = plant.CreateDefaultContext()
    qd0, qd_dot0, _ = prepared.trajectory.Eval(0.0)
    alpha = prepared.gains.alpha
    kinetic, barrier = 0.0, 0.0
    for e0 in initial_errors(prepared):
        r0 = qd_dot0 - prepared.v0 + alpha * e0
        kinetic = max(kinetic, 0.5 * r0 @ mass_matrix(plant, context, qd0 - e0) @ r0)
        barrier = max(barrier, design.potential(e0))
    theta = samples.theta
    adaptation = max(
        0.5 * (theta - start) @ ((theta - start) / prepared.gains.Gamma)
        for start in initial_estimates(prepared, theta)
    )
    parts = {"kinetic": kinetic, "barrier": barrier, "adaptation": adaptation}
    return {"V0": kinetic + barrier + adaptation, "parts": parts}


def initial_torque(
    prepared: PreparedScenario, design: GainDesign, samples: LoopSamples
) -> np.ndarray:
    """max |τ_i(0)| of the law over the initial errors and θ̂(0) (eq. 18):
    exact, as τ(0) depends on e(0), ė(0) and θ̂(0) only."""
    _, qd_dot0, _ = prepared.trajectory.Eval(0.0)
    peak = np.zeros(len(qd_dot0))
    starts = initial_estimates(prepared, samples.theta)
    for e0, start in itertools.product(initial_errors(prepared), starts):
        r0 = qd_dot0 - prepared.v0 + prepared.gains.alpha * e0
        tau = control_torque(
            prepared.gains, samples.Yd0, start, e0, r0, design.gain(e0)
        )
        peak = np.maximum(peak, np.abs(tau))
    return peak


def chi_sampled_ratio(prepared: PreparedScenario, count: int = 2000, seed: int = 1):
    """max ‖χ‖ / (ρ1‖e‖ + ρ2‖r‖) over random points of the region ρ is for
    (|e_i| < Δ_i, ‖r‖ ≤ rho_r_max), drawn afresh (seed 1, not estimate_rho's)."""
    s = prepared.scenario
    rng = np.random.default_rng(seed)
    n, alpha = len(prepared.Delta), prepared.gains.alpha
    t = rng.uniform(0.0, s.duration, count)
    e = rng.uniform(-1, 1, (count, n)) * prepared.Delta * rng.uniform(size=(count, 1))
    direction = rng.standard_normal((count, n))
    r = (
        direction
        / np.linalg.norm(direction, axis=1, keepdims=True)
        * s.controller.rho_r_max
        * rng.uniform(size=(count, 1))
    )
    desired = [prepared.trajectory.Eval(ti) for ti in t]
    qd = np.array([d[0] for d in desired])
    qd_dot = np.array([d[1] for d in desired])
    q, v = qd - e, qd_dot - (r - alpha * e)
    ratios = chi_ratio(prepared.plant, prepared.trajectory, prepared.gains, t, q, v)
    return float(np.max(ratios))


def gains_entry(prepared: PreparedScenario, name: str) -> dict:
    """The controller keys of ``prepared`` as in a scenario, for design ``name``."""
    c, g = prepared.scenario.controller, prepared.gains
    entry = {
        "alpha": g.alpha.tolist(),
        "Kr": g.Kr.tolist(),
        "Delta": prepared.Delta.tolist(),
        "Gamma": list(c.Gamma),
        "kn": g.kn,
    }
    if c.rho == "auto":
        entry.update(rho="auto", rho_r_max=c.rho_r_max, rho_margin=c.rho_margin)
    entry.update(rho1=list(g.rho1), rho2=list(g.rho2))
    entry["designs"] = {name: {"k": prepared.designs[name].k.tolist()}}
    return entry


def assess(
    prepared: PreparedScenario,
    name: str,
    samples: LoopSamples,
    margin: float = DEFAULT_MARGIN,
    hold: float | None = None,
) -> Assessment:
    """Judges design ``name`` of ``prepared`` (see :class:`Assessment`)."""
    g, design = prepared.gains, prepared.designs[name]
    c = prepared.scenario.controller
    Ke0 = design.gain_at_zero()
    R = robust_gain(g, np.zeros(len(g.alpha)))
    D = linearization.damping(g.Kr, R)
    lyapunov = initial_lyapunov(prepared, design, samples)
    V0 = lyapunov["V0"]
    e0 = initial_errors(prepared)
    tau0 = initial_torque(prepared, design, samples)
    need = np.max(np.abs(samples.tau), axis=0)
    peak = np.maximum(tau0, need)
    effort = limits.effort_limits(prepared.plant)
    gain_margin = gain_condition_margin(g, Ke0)
    lambda_Ke_alpha = float(np.min(Ke0 * g.alpha))
    r_reach = math.sqrt(2.0 * V0 / samples.m1)
    chi = chi_sampled_ratio(prepared)
    load = load_of(prepared, samples, hold)
    peak_e = peak_error(design, np.diag(D) * g.alpha, load)
    conditions = {
        "initial_error_inside_Delta": Condition(
            float(np.max(np.abs(e0) / prepared.Delta)),
            "< 1",
            bool(np.all(np.abs(e0) < prepared.Delta)),
            True,
            "max |e_i(0)|/Δ_i over the initial errors: V is defined there",
        ),
        "gain_condition": Condition(
            gain_margin,
            "> 0",
            gain_margin > 0,
            True,
            "λmin(Ke(0) α) − 1/(4 kn) (eq. 31); Ke only grows with |e|",
        ),
        "Kr_positive": Condition(
            float(np.min(g.Kr)),
            "> 0",
            bool(np.min(g.Kr) > 0),
            True,
            "λmin(Kr): with the gain condition, β > 0 (eq. 32)",
        ),
        "chi_bound_sampled": Condition(
            chi,
            "<= 1",
            chi <= 1.0,
            True,
            "max ‖χ‖/(ρ1‖e‖ + ρ2‖r‖) over fresh samples of |e_i| < Δ_i, "
            f"‖r‖ ≤ {c.rho_r_max:g} (eq. 17)",
        ),
        "gain_margin": Condition(
            gain_margin / lambda_Ke_alpha,
            f">= {margin:g}",
            gain_margin >= margin * lambda_Ke_alpha * (1.0 - 1e-12),
            False,
            "(λmin(Ke(0) α) − 1/(4 kn)) / λmin(Ke(0) α): the design's margin",
        ),
        "chi_region_covers_V0": Condition(
            r_reach,
            f"<= {c.rho_r_max:g}",
            r_reach <= c.rho_r_max,
            False,
            "√(2 V(0)/λmin(M)), the largest ‖r‖ with V ≤ V(0), against rho_r_max "
            "(beyond it eq. 17 is not sampled: the runs check it)",
        ),
        "load_held": Condition(
            float(np.max(peak_e)),
            f"<= {load.hold:.3g}",
            bool(np.max(peak_e) <= load.hold * (1.0 + 1e-9)),
            False,
            "the largest |e_i|/Δ_i the energy balance allows while θ̂(0) misses "
            "the trajectory's torque (a step at t = 0, damping left out)",
        ),
        "effort": Condition(
            float(np.max(peak / effort)),
            "<= 1",
            bool(np.all(peak <= effort)),
            False,
            "max_i predicted peak |τ_i| / effort limit_i (the model's; none: 0)",
        ),
    }
    return Assessment(
        design=name,
        gains=gains_entry(prepared, name),
        Ke0=Ke0,
        robust_gain=float(R),
        beta=float(beta(g, Ke0)),
        conditions=conditions,
        fastest_rate=float(
            np.max(linearization.linearized_rates(samples, D, Ke0, g.alpha))
        ),
        model_rate=linearization.model_rate(samples, D, Ke0, g.alpha),
        fastest_rate_bound=linearization.rate_bound(
            samples, D, Ke0, g.alpha, g.rho1[0], g.rho2[0]
        ),
        rk2_max_step=linearization.rk2_max_step(samples, D, Ke0, g.alpha),
        predicted_sample_period=linearization.sample_period(samples, D, Ke0, g.alpha),
        sample_period_rule=linearization.sample_period_rule(samples, D),
        V0=V0,
        V0_parts=lyapunov["parts"],
        certified_e_bound=design.certified_bound(V0),
        trajectory_torque=need,
        initial_torque=tau0,
        predicted_peak_torque=peak,
        effort_limit=effort,
        peak_error=peak_e,
    )
