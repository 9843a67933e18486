"""The tracking-error gain designs of the paper, each with its barrier term.

For joint i with bound Δ_i > 0 and gain k_i > 0 (all maps act per joint):

- ``log``   (eq. (23)):  Ke_i(e) = k_i / (Δ_i² − e_i²),
  barrier term of V (eq. (25)): (k_i/2) ln(Δ_i² / (Δ_i² − e_i²)).
- ``tan``   (eq. (24)):  Ke_i(e) = k_i (1 + tan²(π/2 · e_i²/Δ_i²)),
  barrier term (eq. (34)): (k_i Δ_i²/π) tan(π/2 · e_i²/Δ_i²); k_i = 1 is the
  paper's second design.
- ``const``: Ke_i = k_i, term (k_i/2) e_i²: plain desired compensation, the
  baseline with no constraint guarantee.

In each design the gradient of the barrier term is Ke(e) e, which is what
makes e^T Ke ė appear in V̇ (eqs. (27), (36)). Because V does not grow
where the theorem's conditions hold, each barrier term is bounded by V(0),
which certifies a bound on |e_i| before any simulation. Pure numpy.

The barrier designs are defined for |e_i| < Δ_i only. The law can still be
handed a *measured* |e_i| ≥ Δ_i (measurement noise, a sampled controller)
while the true error is inside: there the tan formula is periodic (finite
again past Δ) and the log formula negative. So the gain the law uses,
:meth:`GainDesign.gain`, holds the formula at its value at the cap
|e_i| = (1 − :data:`BARRIER_CAP_MARGIN`) Δ_i for every |e_i| past it: finite,
and non-decreasing in |e_i| everywhere. The barrier term of V and its
gradient (:meth:`GainDesign.potential_gradient`, what V̇ needs) are the
paper's, unheld: V is evaluated on the true state, which the barrier keeps
inside.
"""

from __future__ import annotations

from abc import ABC, abstractmethod

import numpy as np

#: The law's gain is held at |e_i| = (1 − this) Δ_i and beyond. With an
#: exact measurement the held law differs from the paper's only in the last
#: millionth of Δ (finer than the default accuracy, 1e-6, resolves), and the
#: held values stay finite and accurately computed: tan k cot²(π·1e-6) ≈
#: 1.0e11 k, its argument 3.1e-6 (1e10 ulps) short of the pole, and log
#: k / (2e-6 Δ²).
BARRIER_CAP_MARGIN = 1e-6


class GainDesign(ABC):
    """A diagonal tracking-error gain Ke(e) with its barrier potential."""

    name: str = ""
    #: Whether the design keeps |e_i| < Δ_i (a barrier design).
    constrains_error: bool = True

    def __init__(self, *, k: np.ndarray, Delta: np.ndarray):
        # Keyword-only: k and Δ have the same shape, and swapped they would
        # make a design that runs.
        self.k = np.asarray(k, dtype=float).copy()
        self.Delta = np.asarray(Delta, dtype=float).copy()
        if self.k.shape != self.Delta.shape or self.k.ndim != 1:
            raise ValueError(
                f"design '{self.name}': k has {self.k.size} entries and Delta "
                f"{self.Delta.size}; they must match the number of joints"
            )
        if not np.all(np.isfinite(self.k)) or np.any(self.k <= 0):
            raise ValueError(f"design '{self.name}': k = {self.k.tolist()} must be > 0")
        if not np.all(np.isfinite(self.Delta)) or np.any(self.Delta <= 0):
            raise ValueError(
                f"design '{self.name}': Delta = {self.Delta.tolist()} must be > 0"
            )
        self._cap2 = self.cap**2  # per call of gain, hot

    @property
    def cap(self) -> np.ndarray:
        """|e_i| from which :meth:`gain` is held: (1 − 1e-6) Δ_i, or ∞ for a
        design with no barrier."""
        if not self.constrains_error:
            return np.full_like(self.Delta, np.inf)
        return (1.0 - BARRIER_CAP_MARGIN) * self.Delta

    def gain(self, e: np.ndarray) -> np.ndarray:
        """Returns the diagonal of Ke(e) as the law uses it: the design's
        formula, held at its value at :attr:`cap` for |e_i| past it."""
        return self.gain_formula(np.minimum(e * e, self._cap2))

    def held_at_cap(self, e: np.ndarray) -> np.ndarray:
        """Per joint (per row of a 2-d ``e``): whether |e_i| ≥ :attr:`cap`, so
        :meth:`gain` holds its value at the cap there."""
        return np.abs(e) >= self.cap

    def potential_gradient(self, e: np.ndarray) -> np.ndarray:
        """∇(barrier term) = Ke(e) e with the formula unheld (|e_i| < Δ_i)."""
        return self.gain_formula(e * e) * e

    @abstractmethod
    def gain_formula(self, e2: np.ndarray) -> np.ndarray:
        """Returns the design's Ke as a function of e_i² (unheld)."""

    @abstractmethod
    def potential(self, e: np.ndarray) -> float | np.ndarray:
        """Returns the barrier term of V, whose gradient is Ke(e) e: a float
        for one sample e (n,), one per row for rows of samples (N, n)."""

    @abstractmethod
    def certified_bound(self, V0: float) -> np.ndarray | None:
        """Returns the a-priori bound on |e_i| implied by V ≤ V(0), or None."""

    def gain_at_zero(self) -> np.ndarray:
        return self.gain(np.zeros_like(self.k))


class LogBarrier(GainDesign):
    """Ke_i = k_i / (Δ_i² − e_i²), eq. (23)."""

    name = "log"

    def gain_formula(self, e2: np.ndarray) -> np.ndarray:
        return self.k / (self.Delta**2 - e2)

    def potential(self, e: np.ndarray) -> float | np.ndarray:
        D2 = self.Delta**2
        return _joint_sum(0.5 * self.k * np.log(D2 / (D2 - e**2)))

    def certified_bound(self, V0: float) -> np.ndarray:
        # (k_i/2) ln(Δ²/(Δ² − e²)) ≤ V0  ⇔  e² ≤ Δ² (1 − exp(−2 V0 / k_i)).
        return self.Delta * np.sqrt(-np.expm1(-2.0 * V0 / self.k))


class TanBarrier(GainDesign):
    """Ke_i = k_i (1 + tan²(π/2 · e_i²/Δ_i²)), eq. (24)."""

    name = "tan"

    def __init__(self, *, k: np.ndarray, Delta: np.ndarray):
        super().__init__(k=k, Delta=Delta)
        self._half_pi_over_Delta2 = 0.5 * np.pi / self.Delta**2  # per call, hot

    def gain_formula(self, e2: np.ndarray) -> np.ndarray:
        return self.k * (1.0 + np.tan(self._half_pi_over_Delta2 * e2) ** 2)

    def potential(self, e: np.ndarray) -> float | np.ndarray:
        D2 = self.Delta**2
        return _joint_sum(self.k * D2 / np.pi * np.tan(0.5 * np.pi * e**2 / D2))

    def certified_bound(self, V0: float) -> np.ndarray:
        # (k Δ²/π) tan(π/2 e²/Δ²) ≤ V0  ⇔  e² ≤ Δ² (2/π) arctan(π V0 / (k Δ²)).
        D2 = self.Delta**2
        return self.Delta * np.sqrt(2.0 / np.pi * np.arctan(np.pi * V0 / (self.k * D2)))


class ConstantGain(GainDesign):
    """Ke = diag(k): the unconstrained desired-compensation baseline."""

    name = "const"
    constrains_error = False

    def gain(self, e: np.ndarray) -> np.ndarray:
        return self.k + 0.0 * e  # no barrier, nothing to hold

    def gain_formula(self, e2: np.ndarray) -> np.ndarray:
        return self.k + 0.0 * e2

    def potential(self, e: np.ndarray) -> float | np.ndarray:
        return _joint_sum(0.5 * self.k * e**2)

    def certified_bound(self, V0: float) -> None:
        return None


GAIN_DESIGNS: dict[str, type[GainDesign]] = {
    cls.name: cls for cls in (LogBarrier, TanBarrier, ConstantGain)
}


def make_gain_design(name: str, k: np.ndarray, Delta: np.ndarray) -> GainDesign:
    """Returns the design called ``name`` ('log', 'tan' or 'const')."""
    if name not in GAIN_DESIGNS:
        raise ValueError(
            f"unknown design '{name}'; choose one of {sorted(GAIN_DESIGNS)}"
        )
    return GAIN_DESIGNS[name](k=k, Delta=Delta)


def _joint_sum(terms: np.ndarray) -> float | np.ndarray:
    """The sum over joints (the last axis): a float for one sample."""
    total = np.sum(terms, axis=-1)
    return float(total) if np.ndim(total) == 0 else total
