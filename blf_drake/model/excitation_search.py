"""The search behind :func:`blf_drake.model.excitation_design.design_excitation`:
the coefficients of an excitation (:mod:`blf_drake.model.excitation`) of
least condition number, inside bounds on q and |q'|.

The measure is log cond(W̃), W = [Y_b(q(t_k), q'(t_k), q''(t_k))]_{k<K}
stacked over one period, t_k = k T / K, K = :data:`CONDITION_SAMPLES` · L,
and W̃ = W with each column scaled to unit norm (:func:`log_condition`). The
rest constraints at t = 0 are eliminated: joint i's coefficients are
x_i = N z_i, N an orthonormal basis of the null space of
:func:`~blf_drake.model.excitation.rest_constraints` (2L × (2L − 2)). The
bounds, at :data:`CONSTRAINT_SAMPLES` · L times per period, are then
inequalities G_i z_i ≤ h_i linear in z.

Seeded and deterministic: :data:`RANDOM_STARTS` random draws z, each
joint's motion scaled to reach between half and all of its bounds; the
:data:`LOCAL_STARTS` best refined by SLSQP (at most :data:`MAX_ITERATIONS`
iterations) with the gradient of log cond through the regressor's
derivatives (differences along q and q', exact along q'', in which Y is
linear); the result scaled back per joint where it leaves the bounds at
:data:`CHECK_SAMPLES` times per period, tightened so that they then hold at
every time (:meth:`_Problem.limits`; the constraints hold at fewer times).
"""

from __future__ import annotations

import numpy as np
import scipy.linalg
import scipy.optimize

from blf_drake.model.batched_regressor import BatchedJointTorqueRegressor
from blf_drake.model.excitation import fourier_basis, rest_constraints

#: Samples per period of the stacked regressor W, per harmonic (K = 10 L:
#: at L = 5 cond over these 50 samples and over 1000 agree to 3 digits on
#: the iiwa and the Panda).
CONDITION_SAMPLES = 10
#: Samples per period, per harmonic, at which the search keeps the bounds.
CONSTRAINT_SAMPLES = 20
#: Samples per period at which the result is checked (and scaled back).
CHECK_SAMPLES = 4000
RANDOM_STARTS = 32
LOCAL_STARTS = 1
MAX_ITERATIONS = 100


def period_times(period: float, count: int) -> np.ndarray:
    """``count`` equally spaced times over one period, from 0 (T excluded)."""
    return np.arange(count) * (period / count)


def log_condition(W: np.ndarray) -> tuple[float, np.ndarray]:
    """log cond(W̃) of W with its columns scaled to unit norm, and its
    gradient with respect to W (from the extreme eigenpairs of W̃ᵀ W̃)."""
    norms = np.linalg.norm(W, axis=0)
    norms = np.where(norms > 0, norms, 1.0)
    Ws = W / norms
    # On a loaded machine numpy's threaded OpenBLAS made W̃ᵀ W̃ (a gemm) and
    # its eigh 50 times slower than one thread: einsum, and scipy's LAPACK,
    # were not.
    eigenvalues, vectors = scipy.linalg.eigh(
        np.einsum("ki,kj->ij", Ws, Ws), driver="evd"
    )
    low = max(eigenvalues[0], np.finfo(float).tiny)
    high = eigenvalues[-1]
    # log cond = (log λmax − log λmin) / 2 and d log λ = 2 vᵀ W̃ᵀ dW̃ v / λ.
    lo, hi = vectors[:, 0], vectors[:, -1]
    G = (Ws @ hi)[:, None] * hi / high - (Ws @ lo)[:, None] * lo / low
    # Through the scaling W̃_c = W_c / |W_c|.
    G = (G - Ws * np.sum(Ws * G, axis=0)) / norms
    return 0.5 * float(np.log(high / low)), G


def search(
    regressor: BatchedJointTorqueRegressor,
    start: np.ndarray,
    period: float,
    harmonics: int,
    bounds: tuple[np.ndarray, np.ndarray, np.ndarray],
    seed: int,
) -> np.ndarray:
    """The coefficients (n, 2L) found; ``bounds`` = (lower, upper, speed):
    lower ≤ q ≤ upper and |q'| ≤ speed, per joint."""
    problem = _Problem(regressor, start, period, harmonics, bounds)
    n, d = problem.n, problem.d
    rng = np.random.default_rng(seed)
    rows = problem.limits(CONSTRAINT_SAMPLES * harmonics)
    draws = [
        _scaled(rng.standard_normal((n, d)), rows, rng.uniform(0.5, 1.0, n)).ravel()
        for _ in range(RANDOM_STARTS)
    ]
    costs = problem.costs(draws)
    G = scipy.linalg.block_diag(*[G for G, _ in rows])
    h = np.concatenate([h for _, h in rows])
    constraint = {"type": "ineq", "fun": lambda z: h - G @ z, "jac": lambda z: -G}
    order = np.argsort(costs, kind="stable")
    found = [draws[order[0]]]
    for k in order[:LOCAL_STARTS]:
        result = scipy.optimize.minimize(
            problem.cost,
            draws[k],
            jac=problem.gradient,
            method="SLSQP",
            constraints=[constraint],
            options={"maxiter": MAX_ITERATIONS, "ftol": 1e-6},
        )
        found.append(result.x)
    check = problem.limits(CHECK_SAMPLES, everywhere=True)
    kept = [_scaled(z.reshape(n, d), check, None).ravel() for z in found]
    best = min(kept, key=problem.cost)
    return best.reshape(n, d) @ problem.null.T


def _scaled(Z: np.ndarray, rows, reach) -> np.ndarray:
    """Z with each joint's motion scaled so that its largest G_i z_i / h_i is
    ``reach[i]`` (``None``: scaled down only, to 1, where it exceeds 1).
    The bounds hold at z = 0 (h ≥ 0: the start is inside them), so every
    scale in [0, 1] of a z that keeps them keeps them; a joint that moves
    against a bound of no room (h = 0) is stopped."""
    Z = Z.copy()
    for i, (G, h) in enumerate(rows):
        Gz = G @ Z[i]
        used = np.max(np.divide(Gz, h, out=np.where(Gz > 0, np.inf, 0.0), where=h > 0))
        if used <= 0.0:
            continue
        Z[i] *= 1.0 / max(used, 1.0) if reach is None else reach[i] / used
    return Z


class _Problem:
    """log cond(W̃) of the free coefficients z (n × d, d = 2L − 2, joint by
    joint), its gradient, and the bounds as G_i z_i ≤ h_i."""

    def __init__(self, regressor, start, period, harmonics, bounds):
        self.regressor = regressor
        self.period, self.harmonics = period, harmonics
        self.start = np.asarray(start, dtype=float)
        self.n = self.start.size
        self.null = scipy.linalg.null_space(rest_constraints(period, harmonics))
        self.d = self.null.shape[1]
        self.K = CONDITION_SAMPLES * harmonics
        times = period_times(period, self.K)
        self.P, self.V, self.A = (
            B @ self.null for B in fourier_basis(times, period, harmonics)
        )
        self.bounds = bounds
        self._memo: tuple | None = None

    def limits(
        self, samples: int, everywhere: bool = False
    ) -> list[tuple[np.ndarray, np.ndarray]]:
        """Per joint (G_i, h_i): G_i z_i ≤ h_i ⇔ the bounds at ``samples``
        times per period, spaced Δ = T / samples.

        ``everywhere``: tightened so that keeping them at the samples keeps
        the bounds at every time. Every time is within Δ/2 of a sample, and
        by Bernstein's inequality for a trigonometric polynomial of degree
        L, max|q''| ≤ L ω max|q'|; so max|q'| ≤ (sampled max|q'|)/(1 − π L/
        samples), and q exceeds its nearest sample by at most Δ/2 max|q'|.
        """
        times = period_times(self.period, samples)
        P, V, _ = (
            B @ self.null for B in fourier_basis(times, self.period, self.harmonics)
        )
        lower, upper, speed = self.bounds
        if everywhere:
            reach = 0.5 * (self.period / samples) * speed
            lower = np.minimum(lower + reach, self.start)
            upper = np.maximum(upper - reach, self.start)
            speed = speed * (1.0 - np.pi * self.harmonics / samples)
        G = np.vstack([P, -P, V, -V])
        ones = np.ones(samples)
        return [
            (
                G,
                np.concatenate(
                    [
                        (upper[i] - self.start[i]) * ones,
                        (self.start[i] - lower[i]) * ones,
                        speed[i] * ones,
                        speed[i] * ones,
                    ]
                ),
            )
            for i in range(self.n)
        ]

    def states(self, Z: np.ndarray):
        """(q, q', q'') at the K times, each (K, n), for Z (n, d)."""
        return self.start + self.P @ Z.T, self.V @ Z.T, self.A @ Z.T

    def cost(self, z: np.ndarray) -> float:
        return self._value(z)[0]

    def costs(self, draws: list[np.ndarray]) -> np.ndarray:
        """log cond of each of several z, in one batch of the regressor."""
        states = [self.states(z.reshape(self.n, self.d)) for z in draws]
        q, v, a = (np.vstack([s[i] for s in states]) for i in range(3))
        Y = self.regressor.calc(q, v, a)
        W = Y.reshape(len(draws), self.K * self.n, Y.shape[-1])
        return np.array([log_condition(w)[0] for w in W])

    def _value(self, z: np.ndarray):
        """(log cond, its gradient with respect to W, Y, the states) at z,
        kept for the gradient at the same z (SLSQP asks for both)."""
        if self._memo is None or not np.array_equal(self._memo[0], z):
            q, v, a = self.states(z.reshape(self.n, self.d))
            Y = self.regressor.calc(q, v, a)
            value, G_W = log_condition(Y.reshape(self.K * self.n, -1))
            self._memo = (z.copy(), (value, G_W.reshape(Y.shape), Y, (q, v, a)))
        return self._memo[1]

    def gradient(self, z: np.ndarray) -> np.ndarray:
        _, G_Y, Y, (q, v, a) = self._value(z)
        n = self.n
        # Y with q_j + h, then q'_j + h, then q''_j + 1, for each j, in one
        # batch: D[m, k] = <G_Y[k], dY_k/dx_m>, x = (q, q', q''). Y is
        # linear in q'': the difference is exact there.
        h = 1e-6
        steps = np.kron(np.diag([h, h, 1.0]), np.eye(n))  # (3n, 3n)
        moved = [(q + dx[:n], v + dx[n : 2 * n], a + dx[2 * n :]) for dx in steps]
        Y_moved = self.regressor.calc(
            *(np.vstack([m[i] for m in moved]) for i in range(3))
        ).reshape(3 * n, *Y.shape)
        D = np.einsum("mkrc,krc->mk", Y_moved - Y, G_Y) / np.diag(steps)[:, None]
        grad = D[:n] @ self.P + D[n : 2 * n] @ self.V + D[2 * n :] @ self.A
        return grad.ravel()
