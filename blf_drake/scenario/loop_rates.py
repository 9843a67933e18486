"""The closed loop linearized at e = r = θ̃ = 0 along the trajectory: the
samples it is built from and the nominal arm's rates under the law.

With r = ė + α e, the closed-loop error system (eq. 21)

    M ṙ = −C r − Kr r − Ke(e) e + χ − (kn ρ1² + ρ2) r + Yd θ̃,   θ̃' = −Γ Ydᵀ r

linearized at e = r = θ̃ = 0, with M = M(qd(t)), Yd = Yd(t) frozen at a
sample t of the trajectory and D = Kr + kn ρ1² + ρ2, is

    M ë + (D' + M α) ė + (K' + D' α) e = Yd θ̃,   θ̃' = −Γ Ydᵀ (ė + α e),
    D' = D + C(qd, qd') − ∂χ/∂r,   K' = Ke(0) − ∂χ/∂e,

θ̃ reduced to the directions Yd(t) excites (θ̃ = Γ^½ V c, Yd Γ^½ = U S Vᵀ:
the others do not move). :func:`loop_samples` gives the gain-free parts at
each sample (M, Yd Γ^½, the nominal arm's own Jacobian from Drake's
dynamics); :func:`linearized_matrix` the nominal arm under the law with
the arm's own terms (C and ∂χ included, by differencing the arm at
(qd, qd') under the torque the trajectory needs), :func:`linearized_rates`
its fastest |λ| per sample.

Here, below the designer, because two users need it: the designer
(:mod:`blf_drake.design.linearization` builds the law's blocks alone, the
bound over every arm, RK2's step and the sample period on it) and the
step prediction of every run (:mod:`.stiffness`). Ke grows with |e| in
the barrier designs: these are the rates near e = 0.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from blf_drake.model.dynamics import coriolis_bilinear, inverse_dynamics, mass_matrix
from blf_drake.scenario.prepared import PreparedScenario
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


def law_jacobian(D, Ke0, alpha) -> np.ndarray:
    """∂τ/∂(q, v) of the law at e = 0 (e = qd − q, ė = qd' − v)."""
    return np.hstack([-(np.diag(Ke0) + D * alpha), -D])


def linearized_matrix(M, Ys, arm, D, Ke0, alpha) -> np.ndarray:
    """The nominal arm under the law, in (δq, δv, c) = (−e, −ė, c)."""
    n, k = len(M), Ys.shape[1]
    B = np.vstack([np.zeros((n, n)), np.linalg.inv(M)])
    A = np.zeros((2 * n + k, 2 * n + k))
    A[: 2 * n, : 2 * n] = arm + B @ law_jacobian(D, Ke0, alpha)
    A[: 2 * n, 2 * n :] = -B @ Ys  # τ = ... + Yd θ̂ = ... − Yd θ̃
    A[2 * n :, :n] = Ys.T * alpha  # c' = −Ysᵀ r = Ysᵀ (δv + α δq)
    A[2 * n :, n : 2 * n] = Ys.T
    return A


def spectral_radius(A: np.ndarray) -> float:
    """max |λ| over the eigenvalues of ``A``."""
    return float(np.max(np.abs(np.linalg.eigvals(A))))


def linearized_rates(samples: LoopSamples, D, Ke0, alpha) -> np.ndarray:
    """Per sample, the fastest |λ| of the nominal arm under the law."""
    return np.array(
        [
            spectral_radius(linearized_matrix(M, Ys, arm, D, Ke0, alpha))
            for M, Ys, arm in zip(samples.M, samples.Ys, samples.arm, strict=True)
        ]
    )
