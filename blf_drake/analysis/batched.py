"""The analysis of a run of the paper's controller, computed after the run.

Evaluated through the controller's output ports at every log sample, e, r,
Ke(e), V and V̇ cost the simulation as much again as the loop itself (each
sample: a mass matrix, an inverse dynamics and two bias terms through
Python), and logging τ costs one more evaluation of the law per sample
(Drake's integrators start each step afresh, so the value computed for the
log is not reused). They follow from what a run logs anyway: t, q, v,
(qd, qd') and θ̂, with qd'' from the trajectory, Yd from the controller's
table and τ its law's (or the logged τ where Yd is computed online).
:func:`lyapunov_series` computes them for all samples at once, with the
arm's dynamics from :class:`blf_drake.model.batched_dynamics.BatchedInverseDynamics`
(rᵀ M r and rᵀ C r from the bodies' kinetic energy, the inverse dynamics by
one pass of Newton–Euler);
the values are those of the ports (the same formulas,
:meth:`~blf_drake.systems.controller.ConstrainedAdaptiveController.CalcLyapunovValue`
and ``CalcLyapunovRate``; equal to 1e-10, τ to the bit, tested), for a
continuous controller that reads the true state (no noise, no sampling:
there the ports are logged and replayed, :mod:`blf_drake.systems.faults`).

:func:`chi_ratios` and :func:`betas` are the theorem check's per-sample
quantities (:func:`blf_drake.analysis.chi_bound.chi_ratio`, eq. (32)) batched the same
way, equal to them to 1e-10.
"""

from __future__ import annotations

import numpy as np

from blf_drake.law.control_law import ControlGains, control_torque, parameter_rate, rho
from blf_drake.model.batched_dynamics import BatchedInverseDynamics
from blf_drake.model.desired_regressor import calc_regressor_batch, sample_trajectory

#: Samples per batch: the arrays of one batch (under 2 MB) stay in cache.
BATCH = 256


def lyapunov_series(
    controller,
    dynamics: BatchedInverseDynamics,
    t: np.ndarray,
    q: np.ndarray,
    v: np.ndarray,
    qd: np.ndarray,
    qd_dot: np.ndarray,
    qd_ddot: np.ndarray,
    theta_hat: np.ndarray,
    tau: np.ndarray | None = None,
) -> dict[str, np.ndarray]:
    """e, r, Ke, V and V̇ (and τ, if not given) at every sample (rows) of a
    run of ``controller``.

    ``controller`` is a
    :class:`~blf_drake.systems.controller.ConstrainedAdaptiveController`; the
    true arm is the one in its analysis context
    (:meth:`~blf_drake.systems.controller.TrueModel.SetTrueParameters`), read
    into ``dynamics`` here. With θ̃ = θ − θ̂ and θ̂' = Γ Ydᵀ r (eqs. (25), (26),
    (34), (35), as the ports):

        V = ½ rᵀ M(q) r + (barrier term) + ½ θ̃ᵀ Γ⁻¹ θ̃,
        V̇ = rᵀ (ID(q, v, qd'' + α ė) − τ) + rᵀ C(q, v) r + (Ke e)ᵀ ė
            − θ̃ᵀ Γ⁻¹ θ̂'.

    Where the controller looks Yd up by time (a table), τ and θ̂' are its
    law's at each sample, computed by the same calls as in the controller
    (so equal to the bit: ``tau`` need not be logged); otherwise Yd is
    evaluated for all samples at once and ``tau``, the logged τ, is needed.
    """
    gains, design = controller.gains, controller.design
    dynamics.SetParameters(controller.true_arm_context)
    e = qd - q
    e_dot = qd_dot - v
    r = e_dot + gains.alpha * e
    Ke = design.gain(e)
    theta_tilde = controller.theta - theta_hat
    by_time = controller.desired_regressor
    theta_hat_dot = None
    if by_time is not None:
        tau = np.empty_like(e)
        theta_hat_dot = np.empty_like(theta_hat)
        for k, time in enumerate(t.tolist()):
            Yd = by_time(time)
            tau[k] = control_torque(gains, Yd, theta_hat[k], e[k], r[k], Ke[k])
            theta_hat_dot[k] = parameter_rate(gains, Yd, r[k])
    elif tau is None:
        raise ValueError("Yd is computed online: the logged τ is needed")
    # A fixed step that crossed Δ logs a sample past it, where the barrier
    # term is not defined: NaN there (the premises judge that step), quietly.
    with np.errstate(invalid="ignore", divide="ignore"):
        barrier = design.potential(e)  # one per row for the shipped designs
        if np.shape(barrier) != (len(t),):  # a design that sums over every axis
            barrier = np.array([design.potential(e_k) for e_k in e])
    V = np.empty(len(t))
    Vdot = np.empty(len(t))
    for start in range(0, len(t), BATCH):
        rows = slice(start, start + BATCH)
        positions = dynamics.positions(q[rows])
        r_k, v_k = r[rows], v[rows]
        r_M_r, r_C_r = dynamics.quadratic_forms(positions, v_k, r_k)
        inverse = dynamics.torque(
            positions, v_k, qd_ddot[rows] + gains.alpha * e_dot[rows]
        )
        if by_time is None:
            Yd = calc_regressor_batch(
                controller.regressor, qd[rows], qd_dot[rows], qd_ddot[rows]
            )
            rate = gains.Gamma * np.einsum("kij,ki->kj", Yd, r_k)
        else:
            rate = theta_hat_dot[rows]
        tilde = theta_tilde[rows]
        V[rows] = (
            0.5 * r_M_r
            + barrier[rows]
            + 0.5 * np.einsum("kj,kj->k", tilde, tilde / gains.Gamma)
        )
        Vdot[rows] = (
            np.einsum("ki,ki->k", r_k, inverse - tau[rows])
            + r_C_r
            + np.einsum("ki,ki->k", design.potential_gradient(e[rows]), e_dot[rows])
            - np.einsum("kj,kj->k", tilde, rate / gains.Gamma)
        )
    return {"e": e, "r": r, "Ke": Ke, "V": V, "Vdot": Vdot, "tau": tau}


def uncertain_dynamics(
    dynamics: BatchedInverseDynamics,
    alpha: np.ndarray,
    q: np.ndarray,
    v: np.ndarray,
    qd: np.ndarray,
    qd_dot: np.ndarray,
    qd_ddot: np.ndarray,
) -> np.ndarray:
    """χ = ID(q, v, qd'' + α ė) + C(q, v) r − ID(qd, qd', qd'') at each row,
    of the arm in ``dynamics`` (eq. (16);
    :func:`blf_drake.model.dynamics.uncertain_dynamics` per sample)."""
    e = qd - q
    e_dot = qd_dot - v
    r = e_dot + alpha * e
    chi = np.empty_like(q)
    for start in range(0, len(q), BATCH):
        rows = slice(start, start + BATCH)
        # ID(q, v, a) + C(q, v) r in one stacked pass: with c(x) = C(q, x) x,
        # symmetric bilinear for the Christoffel C, c(v + r/2) = c(v) + C(q, v) r
        # + c(r/2), so ID(q, v + r/2, a) − [c(r/2) + Fd r/2] is it.
        half = 0.5 * r[rows]
        a = qd_ddot[rows] + alpha * e_dot[rows]
        shifted, correction = dynamics.torque(
            dynamics.positions(q[rows]),
            np.stack([v[rows] + half, half]),
            np.stack([a, np.zeros_like(a)]),
            gravity=[True, False],
            damping=[True, True],
        )
        chi[rows] = (
            shifted
            - correction
            - dynamics.torque(dynamics.positions(qd[rows]), qd_dot[rows], qd_ddot[rows])
        )
    return chi


def chi_ratios(
    dynamics: BatchedInverseDynamics,
    gains: ControlGains,
    q: np.ndarray,
    v: np.ndarray,
    qd: np.ndarray,
    qd_dot: np.ndarray,
    qd_ddot: np.ndarray,
) -> np.ndarray:
    """‖χ‖ / (ρ1(‖e‖) ‖e‖ + ρ2(‖e‖) ‖r‖) at each row (0 where e = r = 0),
    χ of :func:`uncertain_dynamics` (:func:`blf_drake.analysis.chi_bound.chi_ratio` per
    sample)."""
    chi = uncertain_dynamics(dynamics, gains.alpha, q, v, qd, qd_dot, qd_ddot)
    e = qd - q
    r = qd_dot - v + gains.alpha * e
    s = np.linalg.norm(e, axis=1)
    bound = rho(gains.rho1, s) * s + rho(gains.rho2, s) * np.linalg.norm(r, axis=1)
    norm_chi = np.linalg.norm(chi, axis=1)
    ratio = np.zeros(len(q))
    positive = bound > 0
    ratio[positive] = norm_chi[positive] / bound[positive]
    ratio[~positive & (norm_chi != 0)] = np.inf
    return ratio


def betas(gains: ControlGains, Ke: np.ndarray) -> np.ndarray:
    """β = min{λmin(Kr), λmin(Ke α) − 1/(4 kn)} at each row of Ke, eq. (32)
    (:func:`blf_drake.law.control_law.beta` per sample)."""
    margin = np.min(Ke * gains.alpha, axis=1) - 1.0 / (4.0 * gains.kn)
    return np.minimum(float(np.min(gains.Kr)), margin)


def fill_lyapunov_series(controller, result, trajectory) -> None:
    """Sets ``result.e``, ``r``, ``Ke``, ``V``, ``Vdot`` (and ``tau`` where it
    was not logged) of a run of the paper's continuous controller from its
    logs (:func:`lyapunov_series`), the true arm being the one in the
    controller's analysis context."""
    if len(result.t) == 0:
        return
    qd_ddot = sample_trajectory(trajectory, result.t)[2]
    series = lyapunov_series(
        controller,
        BatchedInverseDynamics(controller.true_arm_plant),
        result.t,
        result.q,
        result.v,
        result.qd,
        result.qd_dot,
        qd_ddot,
        result.theta_hat,
        result.tau,
    )
    for name, value in series.items():
        setattr(result, name, value)
