"""The physically consistent estimate: least squares over the full
parameters with every body's pseudo-inertia ⪰ 0, as a semidefinite program.

    minimize   ‖R T θ − Qᵀ y‖² + λ ‖S⁻¹ (θ − θ_nominal)‖²
    subject to J(θ_B) ⪰ ε (scaled)     for every moving body B,
               damping ≥ 0, reflected inertia ≥ 0 (held at 0 on a
               joint the model gives no drive),

with Q R the weighted base rows (:mod:`.least_squares`), T the base map
(θ_b = T θ), J the pseudo-inertia (:mod:`blf_drake.model.full_parameters`)
and S the parameters' scales. The data fix only T θ; the prior term (weight
λ = ``prior_weight`` × the smallest singular value² of R T S, so that it
moves no identifiable direction by more than about that fraction) pulls
the rest toward the nominal model. A sensor log's reflected inertias are
held at the nominal ones (:mod:`.samples`).

Scaling: each body's mass, first moment and inertia by m, m L and m L²
(m its nominal mass, L its nominal radius of gyration √(tr Ī / 2m); the
arm's median ones for a body without mass), and J
by diag(1/L, 1/L, 1/L, 1)/√m, so that every entry is of order one. Solved
by Clarabel through Drake's ``MathematicalProgram``.
"""

from __future__ import annotations

import numpy as np
from pydrake.solvers import ClarabelSolver, MathematicalProgram

from blf_drake.model.full_parameters import BODY_PARAMETERS, pseudo_inertia_basis

#: The smallest eigenvalue the scaled pseudo-inertia keeps.
EPSILON = 1e-6
#: Default weight of the pull toward the nominal model.
PRIOR_WEIGHT = 1e-3
#: Scales of a joint's damping and reflected inertia where the nominal is 0.
DAMPING_SCALE, REFLECTED_SCALE = 0.1, 0.01


def parameter_scales(nominal: np.ndarray, bodies: int, joints: int) -> np.ndarray:
    """S: the order of magnitude of each full parameter (module docstring)."""
    scales = np.empty_like(nominal)
    blocks = nominal[: BODY_PARAMETERS * bodies].reshape(bodies, BODY_PARAMETERS)
    masses = blocks[:, 0]
    gyration = np.sum(blocks[:, 4:7], axis=1) / (2.0 * np.where(masses > 0, masses, 1))
    massive = masses > 0
    # A body without nominal mass (a frame, a flange a payload may ride on)
    # takes the arm's median mass and radius of gyration.
    m_typical = float(np.median(masses[massive])) if massive.any() else 1.0
    L2_typical = float(np.median(gyration[massive])) if massive.any() else 0.01
    for k in range(bodies):
        m = masses[k] if massive[k] else m_typical
        L2 = max(gyration[k] if massive[k] else L2_typical, 1e-6)
        L = np.sqrt(L2)
        scales[BODY_PARAMETERS * k : BODY_PARAMETERS * (k + 1)] = [
            m,
            m * L,
            m * L,
            m * L,
            *([m * L2] * 6),
        ]
    start = BODY_PARAMETERS * bodies
    damping = nominal[start : start + joints]
    reflected = nominal[start + joints :]
    scales[start : start + joints] = np.maximum(damping, DAMPING_SCALE)
    scales[start + joints :] = np.maximum(reflected, REFLECTED_SCALE)
    return scales


def consistent_estimate(
    R: np.ndarray,
    y: np.ndarray,
    T: np.ndarray,
    nominal: np.ndarray,
    bodies: int,
    joints: int,
    *,
    prior_weight: float = PRIOR_WEIGHT,
    fixed_reflected: bool = False,
) -> np.ndarray:
    """The full θ minimizing ‖R T θ − y‖² + prior, consistent (module
    docstring). ``fixed_reflected``: hold the reflected inertias nominal.
    RuntimeError if the solver fails."""
    if not (np.isfinite(prior_weight) and prior_weight >= 0):
        raise ValueError(f"prior_weight = {prior_weight}: must be >= 0")
    p = len(nominal)
    S = parameter_scales(nominal, bodies, joints)
    A = R @ T * S
    prog = MathematicalProgram()
    z = prog.NewContinuousVariables(p, "z")
    prog.Add2NormSquaredCost(A, y, z)
    singular = np.linalg.svd(A, compute_uv=False)
    smallest = singular[min(len(singular), np.linalg.matrix_rank(A)) - 1]
    lam = prior_weight * smallest**2
    if lam > 0:
        prog.Add2NormSquaredCost(
            np.sqrt(lam) * np.eye(p), np.sqrt(lam) * nominal / S, z
        )
    basis = pseudo_inertia_basis()
    for k in range(bodies):
        block = slice(BODY_PARAMETERS * k, BODY_PARAMETERS * (k + 1))
        s = S[block]
        m, L = s[0], s[1] / s[0]
        D = np.diag([1 / L, 1 / L, 1 / L, 1.0]) / np.sqrt(m)
        F = [-EPSILON * np.eye(4)] + [
            D @ F_k @ D * s_k for F_k, s_k in zip(basis, s, strict=True)
        ]
        prog.AddLinearMatrixInequalityConstraint(F, z[block])
    start = BODY_PARAMETERS * bodies
    prog.AddBoundingBoxConstraint(0.0, np.inf, z[start : start + joints])
    reflected = np.arange(start + joints, start + 2 * joints)
    # A joint without a drive in the model (reflected inertia 0) has none.
    held = reflected if fixed_reflected else reflected[nominal[reflected] == 0.0]
    free = np.setdiff1d(reflected, held)
    if held.size:
        values = nominal[held] / S[held]
        prog.AddBoundingBoxConstraint(values, values, z[held])
    if free.size:
        prog.AddBoundingBoxConstraint(0.0, np.inf, z[free])
    result = ClarabelSolver().Solve(prog)
    if not result.is_success():
        raise RuntimeError(
            f"the consistent estimate's SDP failed ({result.get_solution_result()})"
        )
    theta = S * result.GetSolution(z)
    theta[held] = nominal[held]  # exactly: the solver meets equalities to ~1e-9
    return theta


def nearest_full(
    theta_base: np.ndarray, T: np.ndarray, nominal: np.ndarray, scales: np.ndarray
) -> np.ndarray:
    """The full θ with T θ = θ_b nearest the nominal in the scaled norm
    ‖S⁻¹(θ − θ_nominal)‖: plain least squares' full parameters."""
    TS = T * scales
    correction = np.linalg.lstsq(TS, theta_base - T @ nominal, rcond=None)[0]
    return nominal + scales * correction
