"""The bound ‖χ‖ ≤ ρ1 ‖e‖ + ρ2 ‖r‖ of eq. (17): estimated, and checked.

A user with a new arm cannot derive ρ1, ρ2 by hand. :func:`estimate_rho`
samples the region a run can reach — t along the desired trajectory,
|e_i| < Δ_i, ‖r‖ ≤ ``r_max`` — evaluates χ from the true model there, and
returns the constants (ρ1, ρ2) that cover every sample while making the
robust gain kn ρ1² + ρ2 of eq. (19) smallest, times a safety ``margin``.
:func:`chi_ratio` evaluates ‖χ‖ / (ρ1 ‖e‖ + ρ2 ‖r‖) along a simulated run,
so that every run says whether the proof's premise held on it.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence

import numpy as np
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.framework import Context

from blf_drake.analysis import batched
from blf_drake.law.control_law import ControlGains, rho
from blf_drake.model.batched_dynamics import BatchedInverseDynamics
from blf_drake.model.desired_regressor import sample_trajectory
from blf_drake.model.dynamics import uncertain_dynamics
from blf_drake.model.trajectories import DesiredTrajectory


@dataclasses.dataclass
class RhoEstimate:
    """Constants ρ1, ρ2 and how they were found."""

    rho1: float
    rho2: float
    margin: float
    r_max: float
    num_samples: int
    #: max ‖χ‖ / (ρ1‖e‖ + ρ2‖r‖) over fresh samples with the margin applied.
    worst_ratio: float


def _sample_region(dynamics, trajectory, Delta, alpha, r_max, duration, count, rng):
    """(e, r, χ), each (count, n), at random points of the reachable region.

    The bound must hold for every mix of ‖e‖ and ‖r‖, so their sizes are
    drawn independently and uniformly (a uniform draw in the 2n-dimensional
    region would put nearly every sample at its surface, where ‖r‖ ≈ r_max
    lets ρ2 hide what only ρ1 can cover when r is small); a tenth of the
    samples have r = 0 and a tenth e = 0. χ of the arm in ``dynamics`` (a
    :class:`~blf_drake.model.batched_dynamics.BatchedInverseDynamics`), for all
    samples at once (:func:`blf_drake.analysis.batched.uncertain_dynamics`).
    """
    n = len(Delta)
    times = np.empty(count)
    e, r = np.zeros((count, n)), np.zeros((count, n))
    for k in range(count):
        times[k] = rng.uniform(0.0, duration)
        e[k] = rng.uniform(-1.0, 1.0, n) * Delta * rng.uniform()
        direction = rng.standard_normal(n)
        r[k] = direction / np.linalg.norm(direction) * r_max * rng.uniform()
    r[0::10] = 0.0
    e[1::10] = 0.0
    qd, qd_dot, qd_ddot = sample_trajectory(trajectory, times)
    q, v = qd - e, qd_dot - (r - alpha * e)
    chi = batched.uncertain_dynamics(
        dynamics, alpha, q, v, qd, qd_dot, qd_ddot
    )
    return e, r, chi


def _sample_arms(dynamics, arms, trajectory, Delta, alpha, r_max, duration, count, rng):
    """:func:`_sample_region`'s (e, r, χ), ``count`` samples of each arm of
    ``arms`` (contexts; None or empty: the arm ``dynamics`` holds), stacked."""
    if not arms:
        return _sample_region(
            dynamics, trajectory, Delta, alpha, r_max, duration, count, rng
        )
    parts = []
    for context in arms:
        dynamics.SetParameters(context)
        parts.append(
            _sample_region(
                dynamics, trajectory, Delta, alpha, r_max, duration, count, rng
            )
        )
    return tuple(np.concatenate(x) for x in zip(*parts, strict=True))


def estimate_rho(
    plant: MultibodyPlant,
    trajectory: DesiredTrajectory,
    Delta: np.ndarray,
    alpha: np.ndarray,
    kn: float,
    duration: float,
    *,
    r_max: float = 1.0,
    margin: float = 1.5,
    num_samples: int = 2000,
    seed: int = 0,
    arms: Sequence[Context] | None = None,
) -> RhoEstimate:
    """Constant ρ1, ρ2 with ‖χ‖ ≤ ρ1 ‖e‖ + ρ2 ‖r‖ over the sampled region.

    Among the (ρ1, ρ2) that cover every sample, the one minimizing
    kn ρ1² + ρ2 (a convex problem in ρ1: ρ2(ρ1) = max_j (‖χ_j‖ − ρ1 ‖e_j‖)/‖r_j‖
    is a maximum of affine functions) is scaled by ``margin`` ≥ 1. The
    worst ratio is then measured on as many fresh samples. χ is that of the
    plant's default parameters, or with ``arms`` (contexts of the plant: a
    set of arms) of each arm in turn, the samples shared among them.
    """
    rng = np.random.default_rng(seed)
    dynamics = BatchedInverseDynamics(plant)  # the plant's default parameters
    count = num_samples if not arms else max(num_samples // len(arms), 20)

    def sample():
        return _sample_arms(
            dynamics, arms, trajectory, Delta, alpha, r_max, duration, count, rng
        )

    e, r, chi = sample()
    a = np.linalg.norm(e, axis=1)
    b = np.linalg.norm(r, axis=1)
    c = np.linalg.norm(chi, axis=1)

    # With r = 0 only ρ1 can cover χ: ρ1 ≥ max ‖χ‖/‖e‖ there.
    rho1_min = float(np.max(c[b == 0] / a[b == 0], initial=0.0))
    has_r = b > 0

    def rho2_for(rho1):
        return max(0.0, float(np.max((c[has_r] - rho1 * a[has_r]) / b[has_r])))

    def cost(rho1):
        return kn * rho1**2 + rho2_for(rho1)

    upper = max(rho1_min, float(np.max(c[a > 0] / a[a > 0])))
    grid = np.linspace(rho1_min, upper, 401)
    best = grid[int(np.argmin([cost(x) for x in grid]))]
    step = grid[1] - grid[0]
    fine = np.linspace(max(rho1_min, best - step), best + step, 401)
    rho1 = float(fine[int(np.argmin([cost(x) for x in fine]))])
    rho1, rho2 = margin * rho1, margin * rho2_for(rho1)

    e, r, chi = sample()
    some = np.any(e, axis=1) | np.any(r, axis=1)
    bound = rho1 * np.linalg.norm(e[some], axis=1) + rho2 * np.linalg.norm(
        r[some], axis=1
    )
    worst = np.max(np.linalg.norm(chi[some], axis=1) / bound)
    return RhoEstimate(rho1, rho2, margin, r_max, num_samples, float(worst))


def chi_ratio(
    plant: MultibodyPlant,
    trajectory: DesiredTrajectory,
    gains: ControlGains,
    t: np.ndarray,
    q: np.ndarray,
    v: np.ndarray,
    contexts: Sequence[Context] | None = None,
) -> np.ndarray:
    """‖χ‖ / (ρ1(‖e‖) ‖e‖ + ρ2(‖e‖) ‖r‖) at each logged sample (0 where e = r = 0).

    χ is evaluated with ``contexts[k]`` of ``plant`` at sample k (the true
    arm's parameters then), by default with the plant's default parameters.
    """
    if contexts is None:
        contexts = [plant.CreateDefaultContext()] * len(t)
    ratios = np.zeros(len(t))
    for k in range(len(t)):
        qd, qd_dot, qd_ddot = trajectory.Eval(t[k])
        chi = uncertain_dynamics(
            plant, contexts[k], q[k], v[k], qd, qd_dot, qd_ddot, gains.alpha
        )
        e = qd - q[k]
        r = qd_dot - v[k] + gains.alpha * e
        s = np.linalg.norm(e)
        bound = rho(gains.rho1, s) * s + rho(gains.rho2, s) * np.linalg.norm(r)
        norm_chi = np.linalg.norm(chi)
        ratios[k] = (
            norm_chi / bound if bound > 0 else (0.0 if norm_chi == 0 else np.inf)
        )
    return ratios


@dataclasses.dataclass(frozen=True)
class RhoOverSet:
    """ρ1, ρ2 of eq. (17) checked over arms of a set and the region a
    certificate allows: ``holds`` where ``worst_ratio`` ≤ 1."""

    holds: bool
    worst_ratio: float
    arms: int
    states: int
    r_max: float
    least_mass_eigenvalue: float


def check_rho_over(
    plant: MultibodyPlant,
    arms: Sequence[Context],
    trajectory: DesiredTrajectory,
    gains: ControlGains,
    e_bound: np.ndarray,
    V0_bound: float,
    duration: float,
    *,
    states: int = 400,
    seed: int = 0,
) -> RhoOverSet:
    """max ‖χ‖ / (ρ1‖e‖ + ρ2‖r‖) over ``states`` samples per arm of ``arms``
    (contexts of ``plant``) in the region V ≤ ``V0_bound`` allows: |e_i| ≤
    ``e_bound``_i and ‖r‖ ≤ r_max = √(2 V̄ / λ), λ the least eigenvalue of
    M(q) found over the arms and the samples (½ rᵀMr ≤ V). Sampled, not
    proven: the estimate of :func:`estimate_rho` covers the nominal arm on
    ‖r‖ ≤ ``rho_r_max`` only."""
    rng = np.random.default_rng(seed)
    n = plant.num_velocities()
    least = np.inf
    for context in arms:
        for t in rng.uniform(0.0, duration, 20):
            qd = trajectory.Eval(t)[0]
            plant.SetPositions(context, qd - rng.uniform(-1.0, 1.0, n) * e_bound)
            M = plant.CalcMassMatrix(context)
            least = min(least, float(np.linalg.eigvalsh(M)[0]))
    r_max = float(np.sqrt(2.0 * V0_bound / least))
    e, r, chi = _sample_arms(
        BatchedInverseDynamics(plant),
        arms,
        trajectory,
        e_bound,
        gains.alpha,
        r_max,
        duration,
        states,
        rng,
    )
    a = np.linalg.norm(e, axis=1)
    bound = rho(gains.rho1, a) * a + rho(gains.rho2, a) * np.linalg.norm(r, axis=1)
    c = np.linalg.norm(chi, axis=1)
    some = bound > 0
    worst = float(np.max(c[some] / bound[some], initial=0.0))
    return RhoOverSet(worst <= 1.0, worst, len(arms), states, r_max, least)
