"""The a-priori certificate: a bound on V(0) over a stated set of arms and
initial states, and the bound on |e_i| it gives every barrier design.

V(0) = ½ r(0)ᵀ M(q(0)) r(0) + Σ_i barrier term(e_i(0)) + ½ θ̃(0)ᵀ Γ⁻¹ θ̃(0)
(eq. (25) with the barrier term of eq. (23) or (24)), θ̃(0) = θ − θ̂(0), over
every arm x of an :class:`~blf_drake.model.uncertainty.ArmBox` and every
initial state with |e_i(0)| ≤ ε Δ_i and |v_i(0) − v0_i| ≤ w. V̄(0) is the
sum of an upper bound of each term:

- **parameter** (proven): θ(x) = θ(c) + D (x − c), so with x = c + H z,
  z ∈ [−1, 1]^K, ½ θ̃ᵀΓ⁻¹θ̃ = f(z) = c0 + bᵀz + zᵀQ z, convex: its maximum
  over the box sits at a vertex (2^K of them). Its bound is the Shor
  relaxation's dual: for any λ ≥ 0 with Λ − Q ≻ 0 (Λ = diag λ), on the box
  Σ_i λ_i (1 − z_i²) ≥ 0, so

      f(z) ≤ c0 + Σλ_i + bᵀz − zᵀ(Λ − Q)z ≤ c0 + Σλ_i + ¼ bᵀ(Λ − Q)⁻¹ b.

  λ comes from the semidefinite program min t s.t.
  [[t − c0 − Σλ, −½bᵀ], [−½b, Λ − Q]] ⪰ 0, λ ≥ 0 (Drake's
  MathematicalProgram, the solver it chooses: Clarabel here); the bound is
  then recomputed from λ in numpy, Λ − Q checked positive definite by a
  Cholesky factorization (λ raised if not), and widened by a relative
  1e-9 for rounding: whatever the solver's accuracy, the number is an upper
  bound.
- **barrier** (proven): separable and increasing in each |e_i|: its value
  at |e_i(0)| = ε Δ_i (or the file's own e(0), if larger).
- **kinetic** (exact over the arms and the velocity box, sampled over
  q(0)): for fixed q(0) and r(0), ½ rᵀ M(q; x) r is affine in x, so its
  maximum over the box is exact (½ rᵀM(q; c)r + Σ_k h_k |½ rᵀ ∂M/∂x_k r|);
  over r it is convex, so at the vertices of r's box; q(0) = qd(0) − e(0)
  is taken at the corners and the centre of the initial-error box, where
  r(0) = qd'(0) − v(0) + α e(0) is largest — M(q) between them is not
  bounded, so this term is sampled.

The certified bound of design d is d.certified_bound(V̄(0)): every run from
the set keeps |e_i| at or below it while the theorem's other premises hold
(ρ1, ρ2 of eq. (17) among them, which are estimated, not proven).
"""

from __future__ import annotations

import dataclasses
import itertools

import numpy as np
from pydrake.solvers import MathematicalProgram, Solve

from blf_drake.analysis.chi_bound import RhoOverSet
from blf_drake.law.barriers import GainDesign
from blf_drake.model.uncertainty import ArmBox

#: Relative widening of the parameter term's bound, for rounding in its
#: recomputation (a few hundred ulps of the largest term).
ROUNDING_MARGIN = 1e-9


@dataclasses.dataclass(frozen=True)
class InitialStates:
    """The initial states of the set: e(0) in the box ±``error`` (per joint,
    absolute) around 0, plus ``own`` (the file's e(0)); v(0) in
    ``v0`` ± ``velocity``."""

    qd0: np.ndarray
    qd_dot0: np.ndarray
    v0: np.ndarray
    own: np.ndarray
    error: np.ndarray
    velocity: float

    def errors(self) -> np.ndarray:
        """The e(0) sampled: the box's corners, its centre and the file's."""
        rows = [self.own, np.zeros_like(self.own)]
        if np.any(self.error > 0):
            signs = np.array(list(itertools.product((-1.0, 1.0), repeat=len(self.own))))
            rows.extend(signs * self.error)
        return np.unique(np.array(rows), axis=0)

    def largest_error(self) -> np.ndarray:
        return np.maximum(self.error, np.abs(self.own))


@dataclasses.dataclass(frozen=True)
class ParameterBound:
    """An upper bound of ½ θ̃ᵀΓ⁻¹θ̃ over the box: ``value``; the multipliers
    λ that prove it; ``solver`` that found them."""

    value: float
    multipliers: np.ndarray
    solver: str


def quadratic_box_bound(c0: float, b: np.ndarray, Q: np.ndarray) -> ParameterBound:
    """A proven upper bound of c0 + bᵀz + zᵀQz over z ∈ [−1, 1]^K (module
    docstring: the Shor dual, solved, then verified)."""
    K = len(b)
    if K == 0:
        return ParameterBound(float(c0), np.zeros(0), "none")
    prog = MathematicalProgram()
    lam = prog.NewContinuousVariables(K, "lambda")
    t = prog.NewContinuousVariables(1, "t")[0]
    # F0 + t F_t + Σ λ_i F_i ⪰ 0 with the matrix [[t − c0 − Σλ, −b/2ᵀ], [−b/2, Λ − Q]].
    F0 = np.zeros((K + 1, K + 1))
    F0[0, 0] = -c0
    F0[0, 1:] = F0[1:, 0] = -0.5 * b
    F0[1:, 1:] = -Q
    Ft = np.zeros_like(F0)
    Ft[0, 0] = 1.0
    Fs = [F0, Ft]
    for i in range(K):
        Fi = np.zeros_like(F0)
        Fi[0, 0] = -1.0
        Fi[i + 1, i + 1] = 1.0
        Fs.append(Fi)
    prog.AddLinearMatrixInequalityConstraint(Fs, np.concatenate([[t], lam]))
    prog.AddBoundingBoxConstraint(0.0, np.inf, lam)
    prog.AddLinearCost(t)
    result = Solve(prog)
    solver = result.get_solver_id().name()
    guess = result.GetSolution(lam) if result.is_success() else None
    return ParameterBound(*_verified_bound(c0, b, Q, guess), solver)


def _verified_bound(c0, b, Q, guess) -> tuple[float, np.ndarray]:
    """c0 + Σλ + ¼ bᵀ(Λ − Q)⁻¹b at λ ≥ ``guess`` with Λ − Q positive
    definite (checked by Cholesky), widened by :data:`ROUNDING_MARGIN`."""
    K = len(b)
    scale = max(float(np.max(np.abs(Q))), 1e-300)
    lam = np.zeros(K) if guess is None else np.maximum(np.asarray(guess), 0.0)
    if guess is None:  # no solver answer: Λ = (λmax(Q) + ...) 1 still proves one
        lam[:] = max(float(np.linalg.eigvalsh(Q)[-1]), 0.0)
    bump = 1e-12 * scale
    for _ in range(400):
        try:
            L = np.linalg.cholesky(np.diag(lam) - Q)
            break
        except np.linalg.LinAlgError:
            lam = lam + bump
            bump *= 4.0
    else:
        raise ValueError(f"no multipliers make Λ − Q positive definite (Q = {Q})")
    y = np.linalg.solve(L, b)
    value = c0 + float(np.sum(lam)) + 0.25 * float(y @ y)
    return value * (1.0 + ROUNDING_MARGIN) + ROUNDING_MARGIN * scale, lam


def parameter_term(
    box: ArmBox, regressor, theta_hat0: np.ndarray, Gamma: np.ndarray
) -> tuple[ParameterBound, float]:
    """(the bound of ½ θ̃ᵀΓ⁻¹θ̃ over the box, its largest value at the box's
    vertices — every one if 2^K ≤ 4096, else 4096 drawn — a lower bound
    that says how tight the first is)."""
    theta_c, D = box.theta_affine(regressor)
    H = box.half_width
    a = theta_c - theta_hat0
    G = 1.0 / np.asarray(Gamma, dtype=float)
    B = D * H  # θ̃ = a + B z
    c0 = 0.5 * float(a @ (G * a))
    b = B.T @ (G * a)
    Q = 0.5 * B.T @ (G[:, None] * B)
    bound = quadratic_box_bound(c0, b, Q)
    z = (box.vertices(limit=4096) - box.centre) / np.where(H > 0, H, 1.0)
    sampled = c0 + z @ b + np.einsum("ij,jk,ik->i", z, Q, z)
    return bound, float(np.max(sampled))


def ellipsoid_parameter_term(
    centre: np.ndarray, shape: np.ndarray, theta_hat0: np.ndarray, Gamma: np.ndarray
) -> float:
    """A bound of ½ θ̃ᵀΓ⁻¹θ̃ over the ellipsoid {θ : (θ − c)ᵀ S⁻¹ (θ − c) ≤ 1}:
    with θ = c + S^½ u, ‖u‖ ≤ 1 and G = Γ⁻¹, the triangle inequality gives
    ½ (‖G^½ (c − θ̂(0))‖ + ‖G^½ S^½‖₂)²."""
    g = 1.0 / np.sqrt(np.asarray(Gamma, dtype=float))
    eigenvalues, vectors = np.linalg.eigh(0.5 * (shape + shape.T))
    root = vectors * np.sqrt(np.clip(eigenvalues, 0.0, None))
    offset = float(np.linalg.norm(g * (centre - theta_hat0)))
    radius = float(np.linalg.norm(g[:, None] * root, 2))
    return 0.5 * (offset + radius) ** 2 * (1.0 + ROUNDING_MARGIN)


def barrier_term(design: GainDesign, states: InitialStates) -> float:
    """The barrier term of V at the largest |e_i(0)| of the set."""
    return float(design.potential(states.largest_error()))


def kinetic_term(
    box: ArmBox, alpha: np.ndarray, states: InitialStates
) -> tuple[float, int]:
    """(max of ½ r(0)ᵀ M(q(0); x) r(0) — exact over x and the velocity box,
    at the sampled q(0) — and how many q(0) were sampled)."""
    errors = states.errors()
    n = len(states.own)
    if states.velocity > 0:
        signs = np.array(list(itertools.product((-1.0, 1.0), repeat=n)))
        dv = signs * states.velocity
    else:
        dv = np.zeros((1, n))
    worst = 0.0
    for e0 in errors:
        M_c, dM = box.mass_affine(states.qd0 - e0)
        r = states.qd_dot0 - states.v0 - dv + alpha * e0  # rows: velocity vertices
        centre = 0.5 * np.einsum("ri,ij,rj->r", r, M_c, r)
        spread = 0.5 * np.abs(np.einsum("ri,kij,rj->rk", r, dM, r)) @ box.half_width
        worst = max(worst, float(np.max(centre + spread)))
    return worst, len(errors)


@dataclasses.dataclass(frozen=True)
class Certificate:
    """V̄(0) of one design over the set, its parts, and the bound on |e_i|."""

    design: str
    V0_bound: float
    parts: dict[str, float]
    e_bound: np.ndarray | None
    proven: list[str]
    sampled: list[str]
    #: The largest ½ θ̃ᵀΓ⁻¹θ̃ found at the box's vertices (≤ the bound).
    parameter_sampled: float
    #: ρ1, ρ2 checked over arms of the set in the region V ≤ V̄(0) allows.
    rho: RhoOverSet | None = None

    def json(self) -> dict:
        """The contract keys: ``a_priori_e_bound`` (per joint), ``V0_bound``,
        ``V0_bound_parts`` {kinetic, barrier, parameter}, ``proven``,
        ``sampled``; and ``parameter_term_at_vertices``."""
        return {
            "a_priori_e_bound": None if self.e_bound is None else self.e_bound.tolist(),
            "V0_bound": self.V0_bound,
            "V0_bound_parts": dict(self.parts),
            "proven": list(self.proven),
            "sampled": list(self.sampled),
            "parameter_term_at_vertices": self.parameter_sampled,
            "rho_over_set": None if self.rho is None else dataclasses.asdict(self.rho),
        }


def certify(
    box: ArmBox,
    regressor,
    designs: dict[str, GainDesign],
    alpha: np.ndarray,
    Gamma: np.ndarray,
    theta_hat0: np.ndarray,
    states: InitialStates,
    ellipsoid: tuple[np.ndarray, np.ndarray, float] | None = None,
) -> dict[str, Certificate]:
    """Each design's :class:`Certificate` over the box and the initial states.

    ``ellipsoid``: (centre, shape, confidence) of an identification's set of
    the regressor's parameters; where its bound of the parameter term is the
    smaller, it is kept, and the certificate says it rests on the true
    parameters lying in it (a statistical statement, not a proof)."""
    parameter, at_vertices = parameter_term(box, regressor, theta_hat0, Gamma)
    parameter_value = parameter.value
    kinetic, q_samples = kinetic_term(box, alpha, states)
    K = len(box.coordinates)
    over = (
        f"parameter term: Shor dual bound over the {K}-coordinate arm box "
        f"(multipliers from {parameter.solver}, verified)"
    )
    assumed = []
    if ellipsoid is not None:
        centre, shape, confidence = ellipsoid
        bound = ellipsoid_parameter_term(centre, shape, theta_hat0, Gamma)
        if bound < parameter_value:
            over = (
                f"parameter term: {bound:.6g} over the identification's "
                f"ellipsoid (the box's bound {parameter_value:.6g})"
            )
            assumed.append(
                f"parameter term: the true base parameters lie in the "
                f"identification's {confidence:.0%} ellipsoid (its covariance "
                "from the fit's residual)"
            )
            parameter_value = bound
    proven = [
        over,
        "barrier term: at the largest initial error",
        "kinetic term: over the arm box and the initial-velocity box, at each "
        "q(0) sampled",
        "e bound: the barrier's inverse of V0_bound",
    ]
    sampled = [
        f"kinetic term: M(q(0)) at {q_samples} initial positions (the corners "
        "and centre of the initial-error box, the file's own)",
        *assumed,
    ]
    out = {}
    for name, design in designs.items():
        barrier = barrier_term(design, states)
        parts = {"kinetic": kinetic, "barrier": barrier, "parameter": parameter_value}
        V0 = kinetic + barrier + parameter_value
        out[name] = Certificate(
            name,
            V0,
            parts,
            design.certified_bound(V0),
            proven,
            sampled,
            at_vertices,
        )
    return out
