"""The closed loop linearized at e = r = θ̃ = 0 along the trajectory: its
fastest rate, RK2's largest stable step and the largest sample period.

The linearized loop itself (eq. 21 at e = r = θ̃ = 0, M and Yd frozen at
each sample, θ̃ reduced to the directions Yd(t) excites) is derived in
:mod:`blf_drake.scenario.loop_rates`, which this module uses; D = Kr +
kn ρ1² + ρ2, D' = D + C(qd, qd') − ∂χ/∂r, K' = Ke(0) − ∂χ/∂e there (it
lives below the designer so that a run's steps are predicted before it
simulates). Three ways to use it, all maxima over the samples:

- :func:`model_rate`: the law's blocks alone (C and ∂χ left out), the
  second-order pencil M ë + (D + M α) ė + (Ke(0) + D α) e = Yd θ̃. It is
  not the arm's rate: χ = M(qd'' + α ė) + … − Yd θ holds M α ė itself, so
  even for M q̈ = τ, ∂χ/∂r = M α cancels the pencil's M α.
- :func:`linearized_rates`: with the arm's own terms, from Drake's forward
  dynamics of the nominal arm differenced at (qd, qd') under the law (the
  design's objective: the real rate of the nominal arm near e = 0).
- :func:`rate_bound`: what no arm with this M(q) can exceed if its χ
  satisfies eq. (17) with ρ1, ρ2 (then ‖∂χ/∂e‖ ≤ ρ1, ‖∂χ/∂r‖ ≤ ρ2, as
  χ(0, 0) = 0). For an eigenpair with eᴴ M e = 1, eliminating r and c,
  λ³ + λ² eᴴ(Mα + D')e + λ eᴴ(D'α + K' + P)e + eᴴ P α e = 0, P = Yd Γ Ydᵀ;
  each coefficient is at most βᵢ = ‖M^-½ Xᵢ M^-½‖ (the arm's terms at most
  their norms over λmin(M)), so |λ| is at most the positive root of
  z³ − β1 z² − β2 z − β3 (Cauchy's bound).

Ke grows with |e| in the barrier designs: these are the rates near e = 0.
RK2's largest stable step (:func:`rk2_stable_step`) is from its stability
region, |1 + hλ + (hλ)²/2| ≤ 1: h|λ| ≤ 2 on the real axis, up to 2.19 off
it, and less towards the imaginary axis (where no h > 0 is stable). The
sampled law (τ held over T, θ̂ advanced by T Γ Ydᵀ r_k) is the arm's
linearization discretized exactly with τ held (:func:`sample_period`).
Pure numpy on top of the arm's samples (:func:`loop_samples`), which, with
:func:`linearized_matrix`, live in :mod:`blf_drake.scenario.loop_rates`:
every run's step prediction uses them too.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from blf_drake.scenario.loop_rates import (
    TRAJECTORY_SAMPLES,
    LoopSamples,
    damping,
    law_jacobian,
    linearized_matrix,
    linearized_rates,
    loop_samples,
    spectral_radius,
)
from blf_drake.systems.integrators import STABILITY_POLYNOMIALS, explicit_stable_step

# The samples, D and the nominal arm's rates are the step prediction's too
# (blf_drake.scenario.loop_rates); the designer's modules use them from here.
__all__ = [
    "TRAJECTORY_SAMPLES",
    "LoopSamples",
    "damping",
    "expm",
    "linearized_matrix",
    "linearized_rates",
    "loop_samples",
    "model_matrix",
    "model_rate",
    "rate_bound",
    "rk2_max_step",
    "rk2_stable_step",
    "sample_period",
    "sample_period_rule",
    "sampled_matrix",
    "stable_period",
]


def model_matrix(M, Ys, D, Ke0, alpha) -> np.ndarray:
    """The law's blocks alone, in (e, ė, c) (see the module docstring)."""
    n, k = len(M), Ys.shape[1]
    Minv = np.linalg.inv(M)
    A = np.zeros((2 * n + k, 2 * n + k))
    A[:n, n : 2 * n] = np.eye(n)
    A[n : 2 * n, :n] = -Minv @ (np.diag(Ke0) + D * alpha)
    A[n : 2 * n, n : 2 * n] = -Minv @ (D + M * alpha)
    A[n : 2 * n, 2 * n :] = Minv @ Ys
    A[2 * n :, :n] = -Ys.T * alpha
    A[2 * n :, n : 2 * n] = -Ys.T
    return A


def sampled_matrix(M, Ys, arm, D, Ke0, alpha, T: float) -> np.ndarray:
    """One period T of the sampled law on the nominal arm: τ held (the
    arm's linearization discretized exactly), θ̂ advanced by T Γ Ydᵀ r_k."""
    n, k = len(M), Ys.shape[1]
    B = np.vstack([np.zeros((n, n)), np.linalg.inv(M)])
    hold = np.zeros((3 * n, 3 * n))
    hold[: 2 * n, : 2 * n], hold[: 2 * n, 2 * n :] = arm, B
    exact = expm(hold * T)
    Phi_arm, Gamma_arm = exact[: 2 * n, : 2 * n], exact[: 2 * n, 2 * n :]
    Phi = np.eye(2 * n + k)
    Phi[: 2 * n, : 2 * n] = Phi_arm + Gamma_arm @ law_jacobian(D, Ke0, alpha)
    Phi[: 2 * n, 2 * n :] = -Gamma_arm @ Ys
    Phi[2 * n :, :n] = T * Ys.T * alpha
    Phi[2 * n :, n : 2 * n] = T * Ys.T
    return Phi


def expm(A: np.ndarray) -> np.ndarray:
    """e^A by scaling and squaring a Taylor series (small, dense A)."""
    norm = float(np.linalg.norm(A, 1))
    squarings = max(0, math.ceil(math.log2(norm)) + 1) if norm > 0.5 else 0
    X = A / 2.0**squarings
    result, term = np.eye(len(A)), np.eye(len(A))
    for k in range(1, 20):  # ‖X‖ ≤ 1/2: the remainder is below 2⁻²⁰/20!
        term = term @ X / k
        result = result + term
    for _ in range(squarings):
        result = result @ result
    return result


def model_rate(samples: LoopSamples, D, Ke0, alpha) -> float:
    """The fastest |λ| of the law's blocks alone (:func:`model_matrix`)."""
    return max(
        spectral_radius(model_matrix(M, Ys, D, Ke0, alpha))
        for M, Ys in zip(samples.M, samples.Ys, strict=True)
    )


def rate_bound(samples: LoopSamples, D, Ke0, alpha, rho1: float, rho2: float):
    """Cauchy's bound on |λ| for every arm with this M whose χ satisfies
    eq. (17) with ρ1, ρ2 (the module docstring), max over the samples."""
    worst = 0.0
    for M, Ys, coriolis in zip(samples.M, samples.Ys, samples.coriolis, strict=True):
        L_inv = np.linalg.inv(np.linalg.cholesky(M))

        def weighted(X, L_inv=L_inv):
            return float(np.linalg.norm(L_inv @ X @ L_inv.T, 2))

        arm_r = (coriolis + rho2) / np.linalg.eigvalsh(M)[0]  # ‖C − ∂χ/∂r‖/λmin
        arm_e = rho1 / np.linalg.eigvalsh(M)[0]
        P = Ys @ Ys.T
        b1 = weighted(M * alpha + D) + arm_r
        b2 = weighted(D * alpha + np.diag(Ke0) + P) + arm_e + arm_r * np.max(alpha)
        b3 = weighted(P * alpha)
        roots = np.roots([1.0, -b1, -b2, -b3])
        worst = max(worst, max(z.real for z in roots if abs(z.imag) <= 1e-9 * abs(z)))
    return worst


def rk2_stable_step(eigenvalues: np.ndarray) -> float:
    """The largest h with |1 + hλ + (hλ)²/2| ≤ 1 for every λ (RK2's region).

    With λ = a + ib, |R(hλ)|² − 1 = h (2a + 2a² h + a|λ|² h² + |λ|⁴ h³/4):
    its first positive root (:func:`~blf_drake.systems.integrators.explicit_stable_step`
    of RK2's polynomial). h|λ| = 2 on the real axis (2.19 at most, near
    144°); on the imaginary axis no h > 0 is stable (0 is returned). Zero
    eigenvalues are skipped.
    """
    return explicit_stable_step(eigenvalues, STABILITY_POLYNOMIALS["runge_kutta2"])


def rk2_max_step(samples: LoopSamples, D, Ke0, alpha) -> float:
    """RK2's largest stable step on the nominal arm's linearization."""
    return min(
        rk2_stable_step(np.linalg.eigvals(linearized_matrix(M, Ys, arm, D, Ke0, alpha)))
        for M, Ys, arm in zip(samples.M, samples.Ys, samples.arm, strict=True)
    )


def stable_period(step: Callable[[float], np.ndarray], start: float) -> float:
    """The largest T from below with ``step(T)`` stable (spectral radius ≤ 1):
    doubling from ``start``, then bisection to 0.1 %."""

    def stable(T: float) -> bool:
        return spectral_radius(step(T)) <= 1.0 + 1e-12

    lo = start
    while not stable(lo):
        lo /= 2.0
    while stable(2.0 * lo):
        lo *= 2.0
    hi = 2.0 * lo
    while hi > lo * 1.001:
        mid = math.sqrt(lo * hi)
        lo, hi = (mid, hi) if stable(mid) else (lo, mid)
    return lo


def sample_period(samples: LoopSamples, D, Ke0, alpha) -> float:
    """The largest sample period at which the sampled law keeps the nominal
    arm's linearization stable, least over the samples."""
    periods = []
    for M, Ys, arm in zip(samples.M, samples.Ys, samples.arm, strict=True):
        rate = spectral_radius(linearized_matrix(M, Ys, arm, D, Ke0, alpha))
        periods.append(
            stable_period(
                lambda T, M=M, Ys=Ys, arm=arm: sampled_matrix(
                    M, Ys, arm, D, Ke0, alpha, T
                ),
                0.1 / rate,
            )
        )
    return min(periods)


def sample_period_rule(samples: LoopSamples, D) -> float:
    """The paper scenario's measured rule 2 λmin(M)/(Kr + kn ρ1² + ρ2)."""
    return 2.0 * samples.m1 / float(np.max(np.diag(D)))
