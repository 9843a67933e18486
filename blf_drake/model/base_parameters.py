"""Base (identifiable) parameters of a linear-in-parameters regressor.

W = [Y(x_1); …; Y(x_K)] stacked over K random states has rank r; a
column-pivoted QR of W (columns scaled to unit norm) picks r independent
columns I, and the others satisfy Y_D = Y_I β at every state,
β = R11⁻¹ R12. Hence Y θ = Y_I θ_b with θ_b = θ_I + β θ_D
(:class:`blf_drake.model.regressor.JointTorqueRegressor` with ``base=True``).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from pydrake.multibody.plant import MultibodyPlant

# Random states stacked to find the base parameters; the seed is fixed so that
# the base set (and its names) is the same on every run.
_BASE_SAMPLES = 300
_BASE_SEED = 0
# Singular values of the scaled W fall in two groups twelve orders apart:
# rounding noise (1e-16 to 1e-14 of σ_max, more where scaling amplifies small
# columns) and real ones (above 1e-2 of σ_max for the arms tested). √ε sits
# in the middle of that gap, far from both.
_RANK_RTOL = float(np.sqrt(np.finfo(float).eps))
# β entries below this are rounding noise of dependencies that are exact.
_BETA_ZERO = 1e-10


def find_base_parameters(
    plant: MultibodyPlant, calc_full: Callable, p: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    """(independent columns I, the map θ ↦ θ_b = θ_I + β θ_D, the singular
    values of the scaled W, the rank tolerance) for the full regressor
    ``calc_full(q, v, vd) -> (n, p)`` of ``plant`` (module docstring)."""
    rng = np.random.default_rng(_BASE_SEED)
    # Joint limits where there are any, one turn otherwise.
    lower = np.maximum(plant.GetPositionLowerLimits(), -np.pi)
    upper = np.minimum(plant.GetPositionUpperLimits(), np.pi)
    n = plant.num_velocities()
    W = np.vstack(
        [
            calc_full(
                rng.uniform(lower, upper),
                rng.standard_normal(n),
                rng.standard_normal(n),
            )
            for _ in range(max(_BASE_SAMPLES, p))
        ]
    )
    # Unit columns make the rank decision independent of units (kg, kg m,
    # kg m², N m s). A column below the tolerance is structurally zero (the
    # iiwa's link_2.mcz: a first moment along an axis through a fixed
    # point): scaled up, its rounding noise would count as an independent
    # direction, so it is zeroed instead.
    scale = np.linalg.norm(W, axis=0)
    zero = scale <= _RANK_RTOL * scale.max()
    scale[zero] = 1.0
    W_scaled = W / scale
    W_scaled[:, zero] = 0.0
    singular_values = np.linalg.svd(W_scaled, compute_uv=False)
    rank_tolerance = float(_RANK_RTOL * singular_values[0])
    r = int(np.sum(singular_values > rank_tolerance))
    # QR of the tall W first: the pivoted QR then runs on a p × p matrix
    # with the same column norms and inner products.
    R, order = pivoted_qr(np.linalg.qr(W_scaled, mode="r"))
    beta_scaled = np.linalg.solve(R[:r, :r], R[:r, r:])
    independent, dependent = order[:r], order[r:]
    beta = beta_scaled / scale[independent][:, None] * scale[dependent]
    beta[np.abs(beta) < _BETA_ZERO] = 0.0
    residual = np.linalg.norm(W[:, dependent] - W[:, independent] @ beta)
    if residual > 1e-8 * np.linalg.norm(W):
        raise RuntimeError(
            f"base parameters: rank {r} leaves a residual {residual:.3g}; "
            "the rank tolerance does not separate the singular values"
        )
    # Base parameters in the order of the full ones, which reads best.
    rows = np.argsort(independent)
    theta_map = np.zeros((r, p))
    theta_map[np.arange(r), independent[rows]] = 1.0
    theta_map[:, dependent] = beta[rows]
    return independent[rows], theta_map, singular_values, rank_tolerance


def pivoted_qr(A: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Householder QR with column pivoting, A[:, order] = Q R.

    At step k the remaining column of largest norm (after projecting out the
    first k) is moved to k, so |R_00| ≥ |R_11| ≥ …: a greedy pick of
    well-conditioned independent columns (numpy has no pivoted QR).
    """
    R = np.array(A, dtype=float)
    rows, cols = R.shape
    order = np.arange(cols)
    for k in range(min(rows, cols)):
        j = k + int(np.argmax(np.linalg.norm(R[k:, k:], axis=0)))
        R[:, [k, j]] = R[:, [j, k]]
        order[[k, j]] = order[[j, k]]
        x = R[k:, k]
        norm_x = np.linalg.norm(x)
        if norm_x == 0.0:
            break
        u = x.copy()
        u[0] += np.copysign(norm_x, x[0])
        u /= np.linalg.norm(u)
        R[k:, k:] -= 2.0 * np.outer(u, u @ R[k:, k:])
    return np.triu(R), order


def combination_name(column: int, theta_map_row: np.ndarray, names: list[str]) -> str:
    """Returns e.g. ``link_2.Izz + 0.484*link_2.mcx``, θ_b = θ_I + Σ β θ_D."""
    terms = [names[column]]
    for j in np.flatnonzero(theta_map_row):
        if j == column:
            continue
        coefficient = theta_map_row[j]
        sign = "-" if coefficient < 0 else "+"
        magnitude = abs(coefficient)
        factor = "" if np.isclose(magnitude, 1.0, rtol=1e-12) else f"{magnitude:.6g}*"
        terms.append(f"{sign} {factor}{names[j]}")
    return " ".join(terms)
