"""How near Δ the errors get while θ̂(0) misses the trajectory's torque.

That last one is not the theorem's: with θ̂(0) = 0 the θ̃ term of V(0)
(½ θᵀ Γ⁻¹ θ) is so large that the certified bound is Δ to within 1e-4 or
far less, and a barrier left to hold a load alone drives |e_i| that close
to Δ, where no integrator resolves it (a log design with Ke(0) = 34 on the
Panda crossed Δ at t = 0.067 s under error-controlled RK3). An energy
balance per joint, the load as a step at t = 0 and damping left out,
estimates the largest |e_i| (:func:`peak_error`), and
:func:`holding_gain` the least Ke_i(0) that keeps it below ``hold`` Δ_i.
"""

from __future__ import annotations

import dataclasses
import itertools

import numpy as np

from blf_drake.design.linearization import LoopSamples
from blf_drake.law.barriers import GainDesign
from blf_drake.scenario import PreparedScenario
from blf_drake.scenario.schema import Scenario, ScenarioError
from blf_drake.systems.diagram import MakeRegressor


def initial_errors(prepared: PreparedScenario) -> np.ndarray:
    """The e(0) the runs start from: every corner of ±initial_error · Δ (the
    ``uncertainty:`` set's if the scenario has one, else the sweep's draws,
    uniform in that box), and the file's own e(0)."""
    s = prepared.scenario
    own = prepared.trajectory.Eval(0.0)[0] - prepared.q0
    fraction = (
        s.sweep.initial_error if s.uncertainty is None else s.uncertainty.initial_error
    )
    if fraction <= 0:
        return own[None, :]
    signs = np.array(list(itertools.product((-1.0, 1.0), repeat=len(own))))
    return np.vstack([signs * fraction * prepared.Delta, own])


def theta_hat0_scales(s: Scenario) -> list[float]:
    """The θ̂(0) scales the runs start from: the sweep's range, or the file's."""
    return list(s.sweep.theta_hat0_scale) or [s.theta_hat0_scale]


def initial_estimates(prepared: PreparedScenario, theta: np.ndarray) -> list:
    """The θ̂(0) the runs start from: the identification's (``theta_hat0:``),
    or each scale of :func:`theta_hat0_scales` × ``theta`` (the nominal θ)."""
    if prepared.identified is not None:
        return [prepared.theta_hat0]
    return [scale * theta for scale in theta_hat0_scales(prepared.scenario)]


def missed_torque(prepared: PreparedScenario, samples: LoopSamples) -> np.ndarray:
    """max over the trajectory and the θ̂(0) of |Yd (θ − θ̂(0))| per joint:
    the torque θ̂(0) misses, θ the nominal arm's."""
    s = prepared.scenario
    if prepared.identified is None:
        miss = max(abs(1.0 - scale) for scale in theta_hat0_scales(s))
        return miss * np.max(np.abs(samples.tau), axis=0)
    regressor = MakeRegressor(prepared.plant, s.regressor)
    error = samples.theta - prepared.theta_hat0
    return np.max(
        [
            np.abs(regressor.calc(*prepared.trajectory.Eval(float(t))) @ error)
            for t in samples.times
        ],
        axis=0,
    )


@dataclasses.dataclass(frozen=True)
class Load:
    """What the errors must carry before θ̂ has learned, per joint.

    ``torque``: L_i = max_t |(1 − s) ID_i(qd, qd', qd'')|, the trajectory's
    torque the estimate θ̂(0) = s θ misses (|Yd (θ − θ̂(0))| for an
    identified θ̂(0), :func:`missed_torque`), taken as a step at t = 0 and
    held (θ̂ learning it is left out: conservative). ``e0``: rows of initial
    |e_i(0)| (aligned with the load: the worst); ``speed``: |ė_i(0)|;
    ``inertia``: max_t M_ii; ``hold``: the largest |e_i|/Δ_i allowed.
    """

    torque: np.ndarray
    e0: np.ndarray
    speed: np.ndarray
    inertia: np.ndarray
    hold: float


def load_of(
    prepared: PreparedScenario, samples: LoopSamples, hold: float | None = None
) -> Load:
    """The :class:`Load` of ``prepared``; ``hold`` by default halfway from
    the largest initial |e_i(0)|/Δ_i to 1."""
    e0 = np.unique(np.abs(initial_errors(prepared)), axis=0)
    reach = float(np.max(e0 / prepared.Delta))
    hold = 0.5 * (1.0 + reach) if hold is None else hold
    if not reach < hold < 1.0:
        raise ScenarioError(
            f"hold = {hold:g}: must be in (max |e_i(0)|/Δ_i = {reach:.3g}, 1): the "
            "errors start there"
        )
    _, qd_dot0, _ = prepared.trajectory.Eval(0.0)
    return Load(
        torque=missed_torque(prepared, samples),
        e0=e0,
        speed=np.abs(qd_dot0 - prepared.v0),
        inertia=np.max([np.diag(M) for M in samples.M], axis=0),
        hold=hold,
    )


def _joint_potential(design: GainDesign, i: int, x: float) -> float:
    e = np.zeros_like(design.Delta)
    e[i] = x
    return design.potential(e)


def _energy_excess(design, i, x, e0, D_alpha, load: Load) -> float:
    """F(x) = Φ_i(x) − Φ_i(e0) − L_i (x − e0) − ½ M_ii ė_i(0)², with Φ_i the
    barrier term plus ½ D_i α_i e² (the spring of e: D r = D ė + D α e).
    Damping left out, the joint's error stops where F = 0 at the latest."""
    spring = _joint_potential(design, i, x) - _joint_potential(design, i, e0)
    spring += 0.5 * D_alpha[i] * (x * x - e0 * e0)
    kinetic = 0.5 * load.inertia[i] * load.speed[i] ** 2
    return spring - load.torque[i] * (x - e0) - kinetic


def holding_gain(unit: GainDesign, D_alpha: np.ndarray, load: Load) -> np.ndarray:
    """Per joint, the least Ke_i(0) whose energy balance (:func:`_energy_excess`)
    stops |e_i| by ``load.hold`` Δ_i; ``unit`` is the design with Ke(0) = 1
    (the barrier term is linear in Ke(0))."""
    least = np.zeros_like(unit.Delta)
    for i, Delta in enumerate(unit.Delta):
        x = load.hold * Delta
        for e0 in load.e0[:, i]:
            rest = _energy_excess(unit, i, x, e0, D_alpha, load)
            barrier = _joint_potential(unit, i, x) - _joint_potential(unit, i, e0)
            # F = Ke0 · barrier + (rest − barrier) ≥ 0:
            least[i] = max(least[i], (barrier - rest) / barrier)
    return least


def peak_error(design: GainDesign, D_alpha: np.ndarray, load: Load) -> np.ndarray:
    """Per joint, the estimated largest |e_i|/Δ_i: the root of the energy
    balance F (convex from e0: its slope f(x) − L_i grows), worst over e0."""
    peaks = np.zeros_like(design.Delta)
    for i, Delta in enumerate(design.Delta):
        for e0 in load.e0[:, i]:
            lo, hi = e0, Delta * (1.0 - 1e-12)
            if _energy_excess(design, i, hi, e0, D_alpha, load) < 0:
                peaks[i] = 1.0
                continue
            if _energy_excess(design, i, lo, e0, D_alpha, load) >= 0 and (
                _energy_excess(design, i, lo + 1e-9 * Delta, e0, D_alpha, load) >= 0
            ):
                peaks[i] = max(peaks[i], lo / Delta)
                continue
            for _ in range(60):
                mid = 0.5 * (lo + hi)
                if _energy_excess(design, i, mid, e0, D_alpha, load) < 0:
                    lo = mid
                else:
                    hi = mid
            peaks[i] = max(peaks[i], hi / Delta)
    return peaks
