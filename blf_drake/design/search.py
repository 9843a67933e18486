"""The search behind :func:`blf_drake.design.gains.design_gains`: one number, c.

Ke_i(0) = max(c/α_i, the least Ke_i(0) that holds the trajectory's torque
within ``hold`` Δ_i while θ̂(0) misses it, :func:`holding_gain`) makes
λmin(Ke(0) α) = c with no joint above it that need not be; kn =
1/(4 (1 − margin) c) is the least kn the margin allows, and the robust gain
kn ρ1² + ρ2 only grows with kn (ρ1, ρ2 estimated for that kn as ``rho:
auto`` does, :func:`blf_drake.analysis.chi_bound.estimate_rho`). Small c needs a large
kn, so a large robust damping and a fast r-loop; large c a stiff e-loop.
:class:`GainSearch` scans c (:class:`TradeOff`), then refines around the
least fastest rate (the faster of log and tan) among the c whose τ(0) at
the worst initial error fits the model's effort limits.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from blf_drake.analysis.chi_bound import RhoEstimate, estimate_rho
from blf_drake.design import linearization
from blf_drake.design.assess import initial_torque
from blf_drake.design.linearization import LoopSamples
from blf_drake.design.load import holding_gain, load_of
from blf_drake.law.barriers import GainDesign
from blf_drake.law.control_law import ControlGains, robust_gain
from blf_drake.model import limits
from blf_drake.scenario import PreparedScenario
from blf_drake.scenario.schema import ScenarioError
from blf_drake.scenario.uncertainty import RHO_ARMS, uncertainty_box

#: The designs whose gains are chosen (the barrier designs).
DESIGNS = ("log", "tan")
#: Golden-section steps of the refinement (the bracket shrinks 0.618×).
REFINE_STEPS = 12
#: τ(0) of a feasible trial stays this fraction below the effort limits, so
#: that the gains rounded up for the file (3 to 4 digits) keep within them:
#: without it the designed iiwa14 tan came to 1.0045 × the limit.
EFFORT_MARGIN = 0.01


@dataclasses.dataclass
class TradeOff:
    """The scan behind the choice. Per c = λmin(Ke(0) α) tried: the least kn
    the margin allows, the robust gain kn ρ1² + ρ2 (ρ estimated for that
    kn), per design its Ke(0) (n, Ke_i(0) = max(c/α_i, what holds the load))
    and fastest rate, and whether τ(0) fits the effort limits. ``chosen`` is
    the c written (after rounding)."""

    alpha: np.ndarray
    c: np.ndarray
    kn: np.ndarray
    robust_gain: np.ndarray
    Ke0: dict[str, np.ndarray]
    fastest_rate: dict[str, np.ndarray]
    feasible: np.ndarray
    chosen: float = math.nan

    @property
    def worst_rate(self) -> np.ndarray:
        """The faster of the designs' rates, per c: what the choice minimizes."""
        return np.max(list(self.fastest_rate.values()), axis=0)


def least_kn(c: float, margin: float) -> float:
    """The least kn with λmin(Ke α) − 1/(4 kn) ≥ margin · c, c = λmin(Ke α)."""
    return 1.0 / (4.0 * (1.0 - margin) * c)


def design_with_gain(design: GainDesign, Ke0: np.ndarray) -> GainDesign:
    """The design of the same kind and Δ with Ke(0) = ``Ke0`` (Ke is linear in k)."""
    unit = type(design)(k=np.ones_like(design.k), Delta=design.Delta).gain_at_zero()
    return type(design)(k=Ke0 / unit, Delta=design.Delta)


class GainSearch:
    """The scan over c = λmin(Ke(0) α) and its refinement (module docstring)."""

    def __init__(self, probe, samples: LoopSamples, margin, hold, effort: bool):
        self._probe, self._samples, self._margin = probe, samples, margin
        self._rho: dict[float, RhoEstimate] = {}
        # The set's corners χ is sampled on (made once for every kn tried).
        self._arms = (
            None
            if probe.scenario.uncertainty is None
            else uncertainty_box(probe).physical_corners(RHO_ARMS)
        )
        self.load = load_of(probe, samples, hold)
        self._effort = limits.effort_limits(probe.plant)
        if not effort:
            self._effort = np.full_like(self._effort, np.inf)
        self._units = {
            name: design_with_gain(probe.designs[name], np.ones(len(samples.tau[0])))
            for name in DESIGNS
        }

    def rho(self, kn: float) -> RhoEstimate:
        """ρ1, ρ2 as ``rho: auto`` estimates them for ``kn`` (checked)."""
        if kn not in self._rho:
            self._rho[kn] = _estimate_rho(self._probe, kn, self._arms)
        return self._rho[kn]

    def trial(self, c: float) -> PreparedScenario:
        """The probe with the least kn for c, its ρ, and in each design
        Ke_i(0) = max(c/α_i, the least that holds the load)."""
        kn = least_kn(c, self._margin)
        rho = self.rho(kn)
        g = self._probe.gains
        gains = ControlGains(
            g.alpha, g.Kr, g.Gamma, kn, (rho.rho1, 0.0), (rho.rho2, 0.0)
        )
        D_alpha = (g.Kr + robust_gain(gains, np.zeros(len(g.alpha)))) * g.alpha
        designs = {
            name: design_with_gain(
                unit, np.maximum(c / g.alpha, holding_gain(unit, D_alpha, self.load))
            )
            for name, unit in self._units.items()
        }
        return dataclasses.replace(self._probe, gains=gains, designs=designs)

    def evaluate(self, c: float) -> dict:
        """kn, robust gain, per design Ke(0) and fastest rate, and whether
        τ(0) is within the effort limits."""
        trial = self.trial(c)
        g = trial.gains
        R = robust_gain(g, np.zeros(len(g.alpha)))
        D = linearization.damping(g.Kr, R)
        Ke0 = {name: d.gain_at_zero() for name, d in trial.designs.items()}
        rates = {
            name: float(
                np.max(linearization.linearized_rates(self._samples, D, K, g.alpha))
            )
            for name, K in Ke0.items()
        }
        feasible = all(
            np.all(
                initial_torque(trial, design, self._samples)
                <= (1.0 - EFFORT_MARGIN) * self._effort
            )
            for design in trial.designs.values()
        )
        return {"kn": g.kn, "R": R, "Ke0": Ke0, "rates": rates, "feasible": feasible}

    def scan(self, c_values: np.ndarray) -> TradeOff:
        rows = [self.evaluate(float(c)) for c in c_values]
        return TradeOff(
            alpha=self._probe.gains.alpha,
            c=np.array(c_values, dtype=float),
            kn=np.array([row["kn"] for row in rows]),
            robust_gain=np.array([row["R"] for row in rows]),
            Ke0={n: np.array([row["Ke0"][n] for row in rows]) for n in DESIGNS},
            fastest_rate={
                n: np.array([row["rates"][n] for row in rows]) for n in DESIGNS
            },
            feasible=np.array([row["feasible"] for row in rows]),
        )

    def refine(self, tradeoff: TradeOff) -> float:
        """Golden-section search in log c around the best feasible c scanned."""
        rates = np.where(tradeoff.feasible, tradeoff.worst_rate, np.inf)
        i = int(np.argmin(rates))
        lo = math.log(tradeoff.c[max(i - 1, 0)])
        hi = math.log(tradeoff.c[min(i + 1, len(tradeoff.c) - 1)])
        best = (float(rates[i]), float(tradeoff.c[i]))

        def rate(log_c: float) -> float:
            nonlocal best
            row = self.evaluate(math.exp(log_c))
            value = max(row["rates"].values()) if row["feasible"] else math.inf
            best = min(best, (value, math.exp(log_c)))
            return value

        golden = (math.sqrt(5.0) - 1.0) / 2.0
        a, b = hi - golden * (hi - lo), lo + golden * (hi - lo)
        fa, fb = rate(a), rate(b)
        for _ in range(REFINE_STEPS):
            if fa <= fb:
                hi, b, fb = b, a, fa
                a = hi - golden * (hi - lo)
                fa = rate(a)
            else:
                lo, a, fa = a, b, fb
                b = lo + golden * (hi - lo)
                fb = rate(b)
        return best[1]

    def infeasible_message(self, tradeoff: TradeOff) -> str:
        """Why no c fits the effort limits: the least excess over the scan."""
        names = limits.velocity_joint_names(self._probe.plant)
        units = limits.joint_units(self._probe.plant)
        best = None
        for c in tradeoff.c:
            trial = self.trial(float(c))
            peak = np.max(
                [
                    initial_torque(trial, d, self._samples)
                    for d in trial.designs.values()
                ],
                axis=0,
            )
            ratio = peak / self._effort
            if best is None or np.max(ratio) < best[0]:
                best = (float(np.max(ratio)), float(c), peak, int(np.argmax(ratio)))
        _, c, peak, i = best
        fraction = self._probe.scenario.sweep.initial_error
        return (
            f"no feasible gains: at the largest initial error (±{fraction:g} Δ) the "
            "law's torque τ(0) exceeds an effort limit for every Ke(0) tried; the "
            f"least excess is at Ke(0) = {c / np.max(tradeoff.alpha):.4g}, where "
            f"|τ_{i + 1}(0)| = {peak[i]:.4g} {units[i][1]} against the limit "
            f"{self._effort[i]:.4g} of joint '{names[i]}' (smaller initial errors, a "
            "larger Δ or a smaller Kr would help)"
        )


def _estimate_rho(prepared: PreparedScenario, kn: float, arms=None) -> RhoEstimate:
    """:func:`estimate_rho` as ``prepare`` calls it (on ``arms``, contexts of
    the set's corners, if given), or ScenarioError."""
    s = prepared.scenario
    try:
        estimate = estimate_rho(
            prepared.plant,
            prepared.trajectory,
            prepared.Delta,
            prepared.gains.alpha,
            kn,
            s.duration,
            r_max=s.controller.rho_r_max,
            margin=s.controller.rho_margin,
            arms=arms,
        )
    except (ValueError, ZeroDivisionError, FloatingPointError) as error:
        raise ScenarioError(f"rho: estimating ρ1, ρ2 failed ({error})") from None
    values = (estimate.rho1, estimate.rho2, estimate.worst_ratio)
    if not all(math.isfinite(x) for x in values) or estimate.worst_ratio > 1.0:
        raise ScenarioError(
            f"rho: χ of arm {s.arm_source().describe()} cannot be bounded by "
            f"ρ1‖e‖ + ρ2‖r‖ on |e_i| < Δ_i, ‖r‖ ≤ {s.controller.rho_r_max:g}: "
            f"the estimate ρ1 = {estimate.rho1:.4g}, ρ2 = {estimate.rho2:.4g} "
            f"leaves fresh samples at {estimate.worst_ratio:.3g} times the bound"
        )
    return estimate
