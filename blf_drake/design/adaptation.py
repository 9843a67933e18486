"""Γ for a stated set of arms: ``design`` with an ``uncertainty:`` section.

The a-priori bound V̄(0) over the set (:mod:`blf_drake.analysis.certificate`)
is kinetic + barrier + parameter, and only the parameter term ½ θ̃ᵀΓ⁻¹θ̃
depends on Γ: Γ → γ Γ divides its bound by γ exactly (the semidefinite
bound is homogeneous in Γ⁻¹). Γ also speeds the loop: Yd Γ^½ → √γ Yd Γ^½ in
the linearization (:mod:`blf_drake.design.linearization`), so the fastest
rate grows with γ. :func:`choose_gamma_scale` takes the largest γ of
:data:`GAMMA_SCALES` whose linearized loop RK2 still steps stably at
:data:`STEP_MARGIN` × the scenario's ``simulator.max_step_size`` (so the
run's steps stay set by that largest step, not by the loop's speed) and,
for a sampled controller, whose predicted largest sample period is still
at least the scenario's: the γ of least a-priori bound under those
conditions. The gains k and kn stay the designed ones (the gain condition
and τ(0) do not depend on Γ).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from blf_drake.design import linearization
from blf_drake.design.linearization import LoopSamples
from blf_drake.law.control_law import robust_gain
from blf_drake.scenario import PreparedScenario
from blf_drake.scenario.uncertainty import certify_scenario

#: The scales of Γ tried (× the scenario's Γ).
GAMMA_SCALES = (1.0, 2.0, 5.0, 10.0, 20.0, 50.0, 100.0, 200.0, 500.0, 1000.0)
#: RK2's largest stable step must stay this many times the run's largest.
STEP_MARGIN = 2.0


@dataclasses.dataclass(frozen=True)
class GammaChoice:
    """The scale chosen, and per scale tried: the fastest rate [1/s], RK2's
    largest stable step [s] and the largest a-priori |e_i|/Δ_i over the
    barrier designs."""

    scale: float
    scales: tuple[float, ...]
    fastest_rate: tuple[float, ...]
    rk2_step: tuple[float, ...]
    a_priori: tuple[float, ...]

    def index(self) -> int:
        return self.scales.index(self.scale)


def scaled_samples(samples: LoopSamples, scale: float) -> LoopSamples:
    """The samples with Γ × ``scale``: Yd (γΓ)^½ = √γ Yd Γ^½."""
    root = float(np.sqrt(scale))
    return dataclasses.replace(samples, Ys=tuple(root * Y for Y in samples.Ys))


def choose_gamma_scale(
    prepared: PreparedScenario, samples: LoopSamples, designs=("log", "tan")
) -> GammaChoice | None:
    """The scale of Γ (module docstring) for the designed ``prepared``; None
    where the scenario has no ``uncertainty:`` section."""
    certificates = certify_scenario(prepared)
    if certificates is None:
        return None
    g = prepared.gains
    D = linearization.damping(g.Kr, robust_gain(g, np.zeros(len(g.alpha))))
    s = prepared.scenario
    floor = STEP_MARGIN * s.simulator.max_step_size
    rates, steps, bounds, allowed = [], [], [], []
    for scale in GAMMA_SCALES:
        scaled = scaled_samples(samples, scale)
        Ke0 = [prepared.designs[n].gain_at_zero() for n in designs]
        rates.append(
            max(
                float(np.max(linearization.linearized_rates(scaled, D, K, g.alpha)))
                for K in Ke0
            )
        )
        steps.append(
            min(linearization.rk2_max_step(scaled, D, K, g.alpha) for K in Ke0)
        )
        period_ok = prepared.sample_period <= 0 or all(
            linearization.sample_period(scaled, D, K, g.alpha)
            >= prepared.sample_period
            for K in Ke0
        )
        worst = 0.0
        for n in designs:
            parts = certificates[n].parts
            V0 = parts["kinetic"] + parts["barrier"] + parts["parameter"] / scale
            bound = prepared.designs[n].certified_bound(V0) / prepared.Delta
            worst = max(worst, float(np.max(bound)))
        bounds.append(worst)
        if steps[-1] >= floor and period_ok:
            allowed.append(scale)
    chosen = max(allowed, default=1.0)
    return GammaChoice(chosen, GAMMA_SCALES, tuple(rates), tuple(steps), tuple(bounds))
