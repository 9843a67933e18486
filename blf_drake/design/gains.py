"""Gains from the theorem's conditions: ``python -m blf_drake design``.

The paper asks for kn "sufficiently high" that λmin(Ke α) > 1/(4 kn)
(eq. 31) and leaves the rest to its reader. :func:`design_gains` takes a
scenario's arm, trajectory, bounds Δ, initial-error range (its ``sweep:``
section), θ̂(0), α and Kr (defaults from the trajectory where absent) and
chooses the barrier gains k_i of log and tan (so Ke(0)) and kn such that

    λmin(Ke(0) α) − 1/(4 kn) ≥ margin · λmin(Ke(0) α)        (default 20 %)

while the loop is as slow as α and Kr allow: the least fastest rate of the
closed loop linearized at e = r = θ̃ = 0 along the trajectory, the nominal
arm's own dynamics included (:mod:`blf_drake.design.linearization`: the model, the
bound that covers every arm satisfying eq. 17, and why). Joints that carry
a large share of the trajectory's torque get a larger Ke_i(0), so that the
barrier is not what holds it while θ̂ learns
(:func:`blf_drake.design.load.holding_gain`), and τ(0) at the worst
initial error must fit the model's effort limits. The search is over one
number (:mod:`blf_drake.design.search`); the numbers written are rounded
up, so the margin still holds. :mod:`blf_drake.design.assess` judges the
designed gains and the scenario's own ones the same way.

:func:`add_design_arguments` and :func:`design_command` are the command
line (``blf_drake.cli.main`` wires them); :mod:`blf_drake.design.report` prints
and writes the report and figures, :mod:`blf_drake.design.scenario_file` the
designed scenario.
"""

from __future__ import annotations

import copy
import dataclasses
import math

import numpy as np

from blf_drake.analysis.chi_bound import RhoEstimate
from blf_drake.design import linearization
from blf_drake.design.adaptation import (
    STEP_MARGIN,
    choose_gamma_scale,
    scaled_samples,
)
from blf_drake.design.assess import DEFAULT_MARGIN, Assessment, assess
from blf_drake.design.linearization import LoopSamples
from blf_drake.design.search import (
    DESIGNS,
    GainSearch,
    TradeOff,
    design_with_gain,
    least_kn,
)
from blf_drake.model import limits
from blf_drake.scenario import PreparedScenario, prepare
from blf_drake.scenario.schema import DesignConfig, Scenario, ScenarioError

#: Designs again with rho_r_max widened to REACH_MARGIN × √(2 V(0)/λmin(M))
#: where the designed V(0) reaches past it, at most this many times.
REACH_PASSES, REACH_MARGIN = 2, 1.1

#: The c = λmin(Ke(0) α) scanned, then refined around the best.
C_GRID = np.logspace(-2.0, 6.0, 41)


@dataclasses.dataclass
class DesignResult:
    """What :func:`design_gains` found.

    ``scenario`` is the designed scenario (the source's, with the chosen
    controller gains and ``rho: auto``) and ``prepared`` it checked;
    ``designs`` judges its log and tan, ``given`` the source's own gains the
    same way (None where it has none); ``notes`` say what was assumed.
    """

    source: str
    scenario: Scenario
    prepared: PreparedScenario
    samples: LoopSamples
    designs: dict[str, Assessment]
    given: dict[str, Assessment | None]
    tradeoff: TradeOff
    margin: float
    notes: list[str]

    @property
    def rho(self) -> RhoEstimate:
        return self.prepared.rho_estimate


def round_up(x: float, digits: int = 3) -> float:
    """``x`` > 0 rounded up to ``digits`` significant digits."""
    exponent = math.floor(math.log10(x)) - digits + 1
    value = math.ceil(x / 10.0**exponent * (1.0 - 1e-12)) * 10.0**exponent
    return float(f"{value:.{digits}g}")


def design_gains(
    source: Scenario | PreparedScenario,
    *,
    margin: float = DEFAULT_MARGIN,
    hold: float | None = None,
    effort_limits: bool = True,
    trajectory_samples: int = linearization.TRAJECTORY_SAMPLES,
    _passes: int = 0,
) -> DesignResult:
    """Chooses k_i of log and tan, and kn, for ``source`` (module docstring).

    Raises ScenarioError for bad input: a Δ not larger than the initial-error
    range, an α or Kr not positive, an arm whose χ cannot be bounded (ρ
    estimation fails, or the regressor misses part of the dynamics), and a
    problem with no feasible gains (the effort limits below what the
    trajectory needs, or below τ(0) at the worst initial error for every
    Ke(0)). ``hold``: the largest |e_i|/Δ_i the errors may reach while θ̂(0)
    misses the trajectory's torque (:class:`blf_drake.design.load.Load`;
    default halfway from the largest initial error to Δ).
    ``effort_limits=False`` lets τ(0) exceed the effort limits (they are
    still reported). Where the designed V(0) lets ‖r‖ reach past
    ``rho_r_max`` (√(2 V(0)/λmin(M)) > rho_r_max, the condition
    ``chi_region_covers_V0``), rho_r_max is widened to 1.1 × that reach and
    the gains chosen again (at most twice), so that ρ1, ρ2 are estimated
    over the region the certificate needs.
    """
    original = source.scenario if isinstance(source, PreparedScenario) else source
    scenario = copy.deepcopy(original)
    _check_inputs(scenario, margin)
    c = scenario.controller
    given_prepared = None
    if c.alpha and c.Kr and any(name in c.designs for name in DESIGNS):
        given_prepared = (
            source
            if isinstance(source, PreparedScenario)
            else prepare(copy.deepcopy(original))
        )
    notes = []
    if c.rho != "auto":
        notes.append(
            f"rho: auto (the scenario gives rho1 = {list(c.rho1)}, rho2 = "
            f"{list(c.rho2)}, which its own gains are judged with)"
        )
    c.rho = "auto"
    for name in DESIGNS:
        if name not in c.designs:
            c.designs[name] = DesignConfig(k=[1.0] * len(c.Delta))
            notes.append(f"design '{name}' added (the scenario has none)")
    missing = [key for key in ("alpha", "Kr") if not getattr(c, key)]
    for key in missing:
        setattr(c, key, [1.0] * len(c.Delta))  # placeholders, to load the arm
    probe = prepare(scenario)
    samples = linearization.loop_samples(probe, trajectory_samples)
    if missing:
        if "alpha" in missing:
            c.alpha = [_default_alpha(probe, samples)] * len(c.Delta)
        if "Kr" in missing:
            c.Kr = [round_up(a * samples.m1) for a in c.alpha]
        notes.append(
            f"{' and '.join(missing)} not given: alpha = {c.alpha}, Kr = {c.Kr} "
            "(α: 2 × the trajectory's fastest rate max|qd''|/max|qd'|; Kr = α "
            "λmin(M))"
        )
        probe = prepare(scenario)
    _check_trajectory_effort(probe, samples)
    search = GainSearch(probe, samples, margin, hold, effort_limits)
    tradeoff = search.scan(C_GRID)
    if not np.any(tradeoff.feasible):
        raise ScenarioError(search.infeasible_message(tradeoff))
    best = search.refine(tradeoff)
    # Numbers a file shows, rounded up so that the margin still holds.
    chosen = search.trial(best)
    alpha = probe.gains.alpha
    Ke0 = {
        name: np.array([round_up(x) for x in design.gain_at_zero()])
        for name, design in chosen.designs.items()
    }
    for name, design in probe.designs.items():
        gain = Ke0.get(name, Ke0["tan"])  # const: tan's Ke(0), for comparison
        c.designs[name].k = [round_up(x, 4) for x in design_with_gain(design, gain).k]
    others = [name for name in probe.designs if name not in DESIGNS]
    if others:
        notes.append(
            f"{', '.join(others)}: given the Ke(0) of tan (no barrier: the theorem "
            "bounds V there but not |e_i| < Δ_i)"
        )
    tradeoff.chosen = min(float(np.min(k * alpha)) for k in Ke0.values())
    c.kn = round_up(least_kn(tradeoff.chosen, margin))
    prepared = prepare(scenario)
    gamma = choose_gamma_scale(prepared, samples)
    if gamma is not None and gamma.scale > 1.0:
        i = gamma.index()
        c.Gamma = [gamma.scale * x for x in c.Gamma]
        notes.append(
            f"Gamma × {gamma.scale:g} for the uncertainty: set: the a-priori "
            f"max |e_i|/Δ_i from {gamma.a_priori[0]:.4g} to {gamma.a_priori[i]:.4g}, "
            f"the fastest rate from {gamma.fastest_rate[0]:.4g} to "
            f"{gamma.fastest_rate[i]:.4g} 1/s, RK2's stable step "
            f"{gamma.rk2_step[i] * 1e3:.3g} ms (at least {STEP_MARGIN:g} × "
            "simulator.max_step_size)"
        )
        prepared = prepare(scenario)
        samples = scaled_samples(samples, gamma.scale)
    designs = {
        name: assess(prepared, name, samples, margin, search.load.hold)
        for name in DESIGNS
    }
    reach = max(a.conditions["chi_region_covers_V0"].value for a in designs.values())
    if reach > c.rho_r_max and _passes < REACH_PASSES:
        # ρ was sampled on ‖r‖ ≤ rho_r_max, but V ≤ V(0) lets ‖r‖ reach
        # further: estimate it there and choose the gains again.
        widened = copy.deepcopy(original)
        widened.controller.rho_r_max = round_up(REACH_MARGIN * reach)
        result = design_gains(
            widened,
            margin=margin,
            hold=hold,
            effort_limits=effort_limits,
            trajectory_samples=trajectory_samples,
            _passes=_passes + 1,
        )
        result.notes.insert(
            0,
            f"rho_r_max {c.rho_r_max:g} -> {widened.controller.rho_r_max:g}: "
            f"V <= V(0) reaches ‖r‖ = √(2 V(0)/λmin(M)) = {reach:.4g}, so ρ1, ρ2 "
            "are estimated out to there",
        )
        result.source = original.name or "scenario"
        return result
    return DesignResult(
        source=original.name or "scenario",
        scenario=scenario,
        prepared=prepared,
        samples=samples,
        designs=designs,
        given={
            name: assess(given_prepared, name, samples, margin, search.load.hold)
            if given_prepared is not None and name in given_prepared.designs
            else None
            for name in DESIGNS
        },
        tradeoff=tradeoff,
        margin=margin,
        notes=notes,
    )


def _check_inputs(s: Scenario, margin: float) -> None:
    """The bad inputs that need no arm: margin, α, Kr, Δ against e(0)."""
    c = s.controller
    if not 0.0 < margin < 1.0:
        raise ScenarioError(f"margin = {margin}: must be in (0, 1)")
    for key, what in (("alpha", "α, the convergence rate of e"), ("Kr", "Kr")):
        values = getattr(c, key)
        if values and not all(math.isfinite(x) and x > 0 for x in values):
            raise ScenarioError(
                f"controller.{key} = {list(values)}: every entry must be > 0 (the "
                f"theorem needs a positive definite {what})"
            )
    fraction = s.sweep.initial_error
    if c.Delta and not fraction < 1.0:
        raise ScenarioError(
            f"controller.Delta = {list(c.Delta)} is not larger than the initial-"
            f"error range: sweep.initial_error = {fraction:g} draws |e_i(0)| up to "
            f"{fraction:g} Δ_i, and the barrier needs |e_i(0)| < Δ_i (give < 1)"
        )


def _default_alpha(probe: PreparedScenario, samples: LoopSamples) -> float:
    """α where the scenario gives none: 2 × the trajectory's fastest rate
    max_i max|qd_i''| / max|qd_i'|, so that e converges faster than qd moves
    (Kr is then α λmin(M): the r-loop of the lightest direction at α)."""
    desired = [probe.trajectory.Eval(t) for t in samples.times]
    speed = np.max(np.abs([d[1] for d in desired]), axis=0)
    acceleration = np.max(np.abs([d[2] for d in desired]), axis=0)
    moving = speed > 0
    return round_up(
        2.0 * float(np.max(acceleration[moving] / speed[moving], initial=0.5))
    )


def _check_trajectory_effort(probe: PreparedScenario, samples: LoopSamples) -> None:
    """No gains help if the trajectory alone needs more than an effort limit."""
    effort = limits.effort_limits(probe.plant)
    need = np.abs(samples.tau)
    names, units = (
        limits.velocity_joint_names(probe.plant),
        limits.joint_units(probe.plant),
    )
    for i in np.flatnonzero(np.max(need, axis=0) > effort):
        k = int(np.argmax(need[:, i]))
        unit = units[i][1]
        raise ScenarioError(
            f"no feasible gains: the trajectory alone needs |τ_{i + 1}| = "
            f"{need[k, i]:.4g} {unit} at t = {samples.times[k]:.3g} s on joint "
            f"'{names[i]}', above its effort limit {effort[i]:.4g} {unit} (the "
            "model's): slow the trajectory down or change it"
        )


# --------------------------------------------------------- the command line
