"""Weighted least squares on the base parameters, and how well the logs
determine them.

With the stacked rows W θ_b = y (:mod:`.samples`), each joint's rows are
weighted by 1/σ_i, σ_i the RMS of its residual after an unweighted fit
(joints differ in torque scale and noise; Gautier's weighted least
squares). The covariance of θ̂_b is f s² (Wᵀ Σ⁻¹ W)⁻¹ with s² the
weighted residual's variance per degree of freedom and f ≥ 1 the
residual's integrated autocorrelation time in samples (1 + 2 Σ ρ_k over the
lags k until ρ_k first drops to 0 or below, the mean over joints): the
samples are filtered, so neighbours are correlated, and f counts how many
of them make one independent sample. With the filter's correlation left
out the ellipsoid would be too small by about √f.

Identifiability: the singular values of W with unit columns (units do not
decide it). Those below :data:`IDENTIFIABLE_RTOL` × the largest are
directions the logs do not excite; a log with any is refused, naming how
many and the base parameters that weigh most in them.
"""

from __future__ import annotations

import dataclasses

import numpy as np

#: Relative singular value (of the unit-column regressor) below which a
#: direction of the base parameters counts as not excited by the logs: at
#: 1e-4 a torque error of 1e-4 of the largest column's contribution moves
#: the estimate by its own size.
IDENTIFIABLE_RTOL = 1e-4
#: Default confidence of the ellipsoid.
CONFIDENCE = 0.95


class PoorlyExcitedError(ValueError):
    """The logs do not determine every base parameter."""


@dataclasses.dataclass
class LeastSquaresFit:
    theta_base: np.ndarray
    covariance: np.ndarray
    #: Per joint, the residual RMS of the unweighted fit (the weights' σ_i).
    joint_sigma: np.ndarray
    #: cond of the fitted rows with unit columns, and their singular values.
    condition_number: float
    singular_values: np.ndarray
    #: Q R = the weighted rows and Qᵀ y the weighted τ: the fit's data term
    #: ‖R θ_b − Qᵀ y‖² (up to a constant), which the consistent estimate uses.
    R: np.ndarray
    projected_torque: np.ndarray
    #: f, the factor the covariance counts for correlated residuals.
    covariance_inflation: float = 1.0

    def ellipsoid(self, confidence: float = CONFIDENCE) -> dict:
        """{θ_b : (θ_b − c)ᵀ S⁻¹ (θ_b − c) ≤ 1}, S = χ²_r(confidence) P."""
        from scipy import stats  # scipy only when an ellipsoid is asked for

        if not 0.0 < confidence < 1.0:
            raise ValueError(f"confidence = {confidence}: must be in (0, 1)")
        r = len(self.theta_base)
        chi2 = float(stats.chi2.ppf(confidence, r))
        return {
            "confidence": confidence,
            "chi2": chi2,
            "centre": self.theta_base.tolist(),
            "shape": (chi2 * self.covariance).tolist(),
        }


def check_excitation(W: np.ndarray, names: list[str], samples: int) -> tuple:
    """(cond, singular values) of W's unit columns; PoorlyExcitedError
    where a direction is not excited (module docstring)."""
    scale = np.linalg.norm(W, axis=0)
    dead = np.flatnonzero(scale == 0.0)
    scale[dead] = 1.0
    _, s, Vt = np.linalg.svd(W / scale, full_matrices=False)
    weak = np.flatnonzero(s < IDENTIFIABLE_RTOL * s[0])
    if weak.size:
        worst = np.abs(Vt[weak[-1]])
        heaviest = [names[j] for j in np.argsort(worst)[::-1][:3]]
        raise PoorlyExcitedError(
            f"{weak.size} of {len(names)} base parameters are not identifiable "
            f"from these logs ({samples} samples): the stacked regressor has "
            f"{weak.size} singular value(s) below {IDENTIFIABLE_RTOL:g} x its "
            f"largest (smallest {s[-1] / s[0]:.2g}); the least excited direction "
            f"is mostly {', '.join(heaviest)}. Log a run that moves every joint "
            "(trajectory: {kind: excitation})"
        )
    return float(s[0] / s[-1]), s


def weighted_least_squares(
    Y: np.ndarray, tau: np.ndarray, names: list[str], samples: int
) -> LeastSquaresFit:
    """The fit of θ_b to rows Y (K, n, r) and τ (K, n) (module docstring)."""
    K, n, r = Y.shape
    if K * n <= r:
        raise PoorlyExcitedError(
            f"{K * n} torque samples for {r} base parameters: log a longer run"
        )
    W, y = Y.reshape(K * n, r), tau.reshape(K * n)
    condition, singular_values = check_excitation(W, names, samples)
    theta = np.linalg.lstsq(W, y, rcond=None)[0]
    residual = (y - W @ theta).reshape(K, n)
    sigma = np.sqrt(np.mean(residual**2, axis=0))
    # A joint fitted exactly (noise-free data) keeps weight 1 in its units.
    floor = max(float(sigma.max()) * 1e-6, np.finfo(float).tiny)
    weight = 1.0 / np.maximum(sigma, floor)
    Ww = (Y * weight[None, :, None]).reshape(K * n, r)
    yw = (tau * weight[None, :]).reshape(K * n)
    theta = np.linalg.lstsq(Ww, yw, rcond=None)[0]
    weighted_residual = yw - Ww @ theta
    s2 = float(np.sum(weighted_residual**2) / (K * n - r))
    inflation = correlation_time(weighted_residual.reshape(K, n))
    Q, R = np.linalg.qr(Ww)
    R_inv = np.linalg.solve(R, np.eye(r))
    covariance = inflation * s2 * (R_inv @ R_inv.T)
    return LeastSquaresFit(
        theta, covariance, sigma, condition, singular_values, R, Q.T @ yw, inflation
    )


def correlation_time(residual: np.ndarray) -> float:
    """f = 1 + 2 Σ_k ρ_k of each column of ``residual`` (K, n) over the lags
    until ρ_k first is ≤ 0, the mean over the columns, at least 1."""
    K = len(residual)
    times = []
    for x in residual.T:
        x = x - x.mean()
        power = float(x @ x)
        if power == 0.0:
            continue
        spectrum = np.fft.rfft(x, 2 * K)
        rho = np.fft.irfft(spectrum * np.conj(spectrum))[:K] / power
        stop = np.flatnonzero(rho[1:] <= 0.0)
        lags = rho[1 : 1 + (stop[0] if stop.size else K - 1)]
        times.append(1.0 + 2.0 * float(np.sum(lags)))
    return max(1.0, float(np.mean(times))) if times else 1.0
