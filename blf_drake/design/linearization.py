"""The closed loop linearized at e = r = θ̃ = 0 along the trajectory: its
fastest rate, RK2's largest stable step and the largest sample period.

With r = ė + α e, the closed-loop error system (eq. 21)

    M ṙ = −C r − Kr r − Ke(e) e + χ − (kn ρ1² + ρ2) r + Yd θ̃,   θ̃' = −Γ Ydᵀ r

linearized at e = r = θ̃ = 0, with M = M(qd(t)), Yd = Yd(t) frozen at a
sample t of the trajectory and D = Kr + kn ρ1² + ρ2, is

    M ë + (D' + M α) ė + (K' + D' α) e = Yd θ̃,   θ̃' = −Γ Ydᵀ (ė + α e),
    D' = D + C(qd, qd') − ∂χ/∂r,   K' = Ke(0) − ∂χ/∂e,

θ̃ reduced to the directions Yd(t) excites (θ̃ = Γ^½ V c, Yd Γ^½ = U S Vᵀ:
the others do not move). Three ways to use it, all maxima over the samples:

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
Pure numpy on top of the arm's samples (:func:`loop_samples`).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable

import numpy as np

from blf_drake.model.dynamics import coriolis_bilinear, inverse_dynamics, mass_matrix
from blf_drake.scenario import PreparedScenario
from blf_drake.scenario.schema import ScenarioError
from blf_drake.systems.diagram import MakeRegressor

#: Trajectory samples the loop is linearized at.
TRAJECTORY_SAMPLES = 101
#: ‖Yd θ − ID(qd, qd', qd'')‖ above this (relative) means the regressor
#: cannot represent the arm: χ(0, 0) ≠ 0 and no ρ1‖e‖ + ρ2‖r‖ bounds χ.
REGRESSOR_TOLERANCE = 1e-6


@dataclasses.dataclass(frozen=True)
class LoopSamples:
    """The gain-free parts of the linearization at each trajectory sample."""

    times: np.ndarray
    #: (N, n, n): M(qd(t)).
    M: np.ndarray
    #: Per sample, Yd Γ^½ on the directions it excites: U S (n × rank).
    Ys: tuple
    #: (N, 2n, 2n): ∂(q', v')/∂(q, v) of the nominal arm at (qd, qd') under
    #: the torque ID(qd, qd', qd'').
    arm: np.ndarray
    #: (N,): ‖C(qd, qd')‖₂.
    coriolis: np.ndarray
    #: (N, n): ID(qd, qd', qd''), what the trajectory needs.
    tau: np.ndarray
    #: Yd(0), and θ of the nominal arm (for τ(0) and V(0)).
    Yd0: np.ndarray
    theta: np.ndarray

    @property
    def m1(self) -> float:
        """The least λmin(M) over the samples."""
        return float(min(np.linalg.eigvalsh(M)[0] for M in self.M))


def loop_samples(
    prepared: PreparedScenario, count: int = TRAJECTORY_SAMPLES
) -> LoopSamples:
    """:class:`LoopSamples` at ``count`` times evenly over the run.

    Raises ScenarioError if the regressor does not reproduce the arm's
    inverse dynamics along the trajectory (then χ(0, 0) ≠ 0: no ρ1, ρ2).
    """
    plant, s = prepared.plant, prepared.scenario
    context = plant.CreateDefaultContext()
    regressor = MakeRegressor(plant, s.regressor)
    theta = regressor.parameters(plant.CreateDefaultContext())
    sqrt_gamma = np.sqrt(prepared.gains.Gamma)
    n = plant.num_velocities()
    times = np.linspace(0.0, s.duration, count)
    rows = []
    for t in times:
        qd, qd_dot, qd_ddot = prepared.trajectory.Eval(t)
        Yd = regressor.calc(qd, qd_dot, qd_ddot)
        tau = inverse_dynamics(plant, context, qd, qd_dot, qd_ddot)
        mismatch = float(np.linalg.norm(Yd @ theta - tau))
        if not mismatch <= REGRESSOR_TOLERANCE * max(1.0, float(np.linalg.norm(tau))):
            raise ScenarioError(
                f"rho: χ of arm {s.arm_source().describe()} cannot be bounded: "
                f"regressor '{s.regressor}' does not reproduce its dynamics "
                f"(‖Yd θ − τ‖ = {mismatch:.3g} at t = {t:.3g} s, where e = r = 0), "
                "so no ρ1‖e‖ + ρ2‖r‖ covers χ (regressor 'automatic' is exact)"
            )
        U, S, _ = np.linalg.svd(Yd * sqrt_gamma, full_matrices=False)
        rank = int(np.sum(S > 1e-9 * max(float(S.max(initial=0.0)), 1.0)))
        C = np.column_stack(
            [coriolis_bilinear(plant, context, qd, qd_dot, w) for w in np.eye(n)]
        )
        rows.append(
            (
                mass_matrix(plant, context, qd),
                U[:, :rank] * S[:rank],
                _arm_jacobian(plant, context, qd, qd_dot, tau),
                float(np.linalg.norm(C, 2)),
                tau,
            )
        )
    M, Ys, arm, coriolis, tau = zip(*rows, strict=True)
    qd0, qd_dot0, qd_ddot0 = prepared.trajectory.Eval(0.0)
    return LoopSamples(
        times,
        np.array(M),
        tuple(Ys),
        np.array(arm),
        np.array(coriolis),
        np.array(tau),
        regressor.calc(qd0, qd_dot0, qd_ddot0),
        theta,
    )


def _arm_jacobian(plant, context, q, v, tau, step: float = 1e-6) -> np.ndarray:
    """∂(q', v')/∂(q, v) of the arm under the constant torque ``tau``
    (central differences of M(q)⁻¹ (τ − C v − G − Fd v))."""
    n = len(q)

    def acceleration(q, v):
        bias = inverse_dynamics(plant, context, q, v, np.zeros(n))
        return np.linalg.solve(mass_matrix(plant, context, q), tau - bias)

    A = np.zeros((2 * n, 2 * n))
    A[:n, n:] = np.eye(n)
    for j in range(2 * n):
        d = np.zeros(2 * n)
        d[j] = step
        plus = acceleration(q + d[:n], v + d[n:])
        minus = acceleration(q - d[:n], v - d[n:])
        A[n:, j] = (plus - minus) / (2.0 * step)
    return A


def damping(Kr: np.ndarray, robust: float) -> np.ndarray:
    """D = Kr + (kn ρ1² + ρ2) I, the damping of r in eq. (21), as a matrix."""
    return np.diag(np.asarray(Kr, dtype=float) + robust)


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


def _law(D, Ke0, alpha) -> np.ndarray:
    """∂τ/∂(q, v) of the law at e = 0 (e = qd − q, ė = qd' − v)."""
    return np.hstack([-(np.diag(Ke0) + D * alpha), -D])


def linearized_matrix(M, Ys, arm, D, Ke0, alpha) -> np.ndarray:
    """The nominal arm under the law, in (δq, δv, c) = (−e, −ė, c)."""
    n, k = len(M), Ys.shape[1]
    B = np.vstack([np.zeros((n, n)), np.linalg.inv(M)])
    A = np.zeros((2 * n + k, 2 * n + k))
    A[: 2 * n, : 2 * n] = arm + B @ _law(D, Ke0, alpha)
    A[: 2 * n, 2 * n :] = -B @ Ys  # τ = ... + Yd θ̂ = ... − Yd θ̃
    A[2 * n :, :n] = Ys.T * alpha  # c' = −Ysᵀ r = Ysᵀ (δv + α δq)
    A[2 * n :, n : 2 * n] = Ys.T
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
    Phi[: 2 * n, : 2 * n] = Phi_arm + Gamma_arm @ _law(D, Ke0, alpha)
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


def _spectral_radius(A: np.ndarray) -> float:
    return float(np.max(np.abs(np.linalg.eigvals(A))))


def model_rate(samples: LoopSamples, D, Ke0, alpha) -> float:
    """The fastest |λ| of the law's blocks alone (:func:`model_matrix`)."""
    return max(
        _spectral_radius(model_matrix(M, Ys, D, Ke0, alpha))
        for M, Ys in zip(samples.M, samples.Ys, strict=True)
    )


def linearized_rates(samples: LoopSamples, D, Ke0, alpha) -> np.ndarray:
    """Per sample, the fastest |λ| of the nominal arm under the law."""
    return np.array(
        [
            _spectral_radius(linearized_matrix(M, Ys, arm, D, Ke0, alpha))
            for M, Ys, arm in zip(samples.M, samples.Ys, samples.arm, strict=True)
        ]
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
    its first positive root. h|λ| = 2 on the real axis (2.19 at most, near
    144°); on the imaginary axis no h > 0 is stable (0 is returned). Zero
    eigenvalues are skipped.
    """
    step = math.inf
    scale = float(np.max(np.abs(eigenvalues), initial=0.0))
    for lam in eigenvalues:
        size2 = abs(lam) ** 2
        if size2 <= (1e-12 * scale) ** 2:
            continue
        a = lam.real
        if a >= 0.0:
            return 0.0
        roots = np.roots([size2**2 / 4.0, a * size2, 2.0 * a * a, 2.0 * a])
        step = min(
            step,
            min(z.real for z in roots if abs(z.imag) <= 1e-9 * abs(z) and z.real > 0),
        )
    return step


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
        return _spectral_radius(step(T)) <= 1.0 + 1e-12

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
        rate = _spectral_radius(linearized_matrix(M, Ys, arm, D, Ke0, alpha))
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
