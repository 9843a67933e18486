"""The control law of the paper, written once, in pure numpy.

Symbols (n joints, p parameters):
    e = qd − q                          tracking error, eq. (12)
    r = ė + α e                         filtered error, eq. (13)
    τ = Yd θ̂ + Kr r + Ke(e) e + vR      control torque, eq. (18)
    vR = (kn ρ1(‖e‖)² + ρ2(‖e‖)) r      robust damping term, eq. (19)
    θ̂' = Γ Ydᵀ r                        adaptation law, eq. (20)
with α, Kr, Γ positive diagonal (stored as their diagonals), kn > 0 and
ρ(s) = c0 + c1 s for each of ρ1, ρ2 (non-negative and non-decreasing).
"""

from __future__ import annotations

import dataclasses
import functools
import math

import numpy as np


def check_vector(
    name: str,
    value,
    size: int | None = None,
    *,
    positive: bool = True,
    nonnegative: bool = False,
) -> np.ndarray:
    """Returns ``value`` as a float vector, or raises ValueError naming ``name``."""
    array = np.atleast_1d(np.asarray(value, dtype=float))
    shown = np.asarray(value).tolist()
    if array.ndim != 1:
        raise ValueError(f"{name} = {shown}: must be a list of numbers")
    if size is not None and array.size != size:
        missing = "missing: it " if array.size == 0 else ""
        raise ValueError(
            f"{name} = {shown}: {missing}must have {size} entries, not {array.size}"
        )
    if not np.all(np.isfinite(array)):
        raise ValueError(f"{name} = {shown}: must be finite (no NaN or infinity)")
    if positive and np.any(array <= 0):
        raise ValueError(f"{name} = {shown}: every entry must be > 0")
    if nonnegative and np.any(array < 0):
        raise ValueError(f"{name} = {shown}: every entry must be >= 0")
    return array


@dataclasses.dataclass(frozen=True)
class ControlGains:
    """The constant gains of eqs. (13), (18), (19), (20).

    ``alpha``, ``Kr`` (n entries) and ``Gamma`` (p entries) are the diagonals
    of positive diagonal matrices; ``rho1`` and ``rho2`` are (c0, c1) of
    ρ(s) = c0 + c1 s, non-negative. Sizes are checked by the controller,
    which knows n and p.
    """

    alpha: np.ndarray
    Kr: np.ndarray
    Gamma: np.ndarray
    kn: float
    rho1: tuple[float, float]
    rho2: tuple[float, float]

    def __post_init__(self):
        set_field = object.__setattr__  # frozen: converted once, here
        for name in ("alpha", "Kr", "Gamma"):
            set_field(self, name, check_vector(name, getattr(self, name)))
        set_field(self, "kn", float(check_vector("kn", self.kn, 1)[0]))
        for name in ("rho1", "rho2"):
            value = check_vector(
                name, getattr(self, name), 2, positive=False, nonnegative=True
            )
            set_field(self, name, (float(value[0]), float(value[1])))

    @functools.cached_property
    def constant_damping(self) -> np.ndarray | None:
        """Kr + kn ρ1² + ρ2 where neither ρ grows with ‖e‖ (both c1 = 0): the
        gain on r in τ is then a constant, computed once (None otherwise).

        Not a field: computed on first use and kept with the instance (the
        gains are frozen), so equality and ``dataclasses.replace`` ignore it.
        """
        if self.rho1[1] != 0.0 or self.rho2[1] != 0.0:
            return None
        # robust_gain's own expression at ‖e‖ = 0: c0 + 0 s = c0 for any s.
        damping = self.Kr + (self.kn * rho(self.rho1, 0.0) ** 2 + rho(self.rho2, 0.0))
        damping.setflags(write=False)  # shared by every call
        return damping


def tracking_error(qd: np.ndarray, q: np.ndarray) -> np.ndarray:
    """e = qd − q, eq. (12)."""
    return qd - q


def filtered_error(e: np.ndarray, e_dot: np.ndarray, alpha: np.ndarray) -> np.ndarray:
    """r = ė + α e, eq. (13)."""
    return e_dot + alpha * e


def rho(coefficients: tuple[float, float], s: float) -> float:
    """ρ(s) = c0 + c1 s, the bounding function of eq. (17)."""
    return coefficients[0] + coefficients[1] * s


def robust_gain(gains: ControlGains, e: np.ndarray) -> float:
    """kn ρ1(‖e‖)² + ρ2(‖e‖), the scalar gain of vR in eq. (19)."""
    s = math.sqrt(float(e @ e))  # ‖e‖; cheaper than np.linalg.norm per call
    return gains.kn * rho(gains.rho1, s) ** 2 + rho(gains.rho2, s)


def damping_gain(gains: ControlGains, e: np.ndarray) -> np.ndarray:
    """Kr + kn ρ1(‖e‖)² + ρ2(‖e‖): the diagonal gain on r in τ, eqs. (18), (19)."""
    constant = gains.constant_damping
    if constant is not None:
        return constant
    return gains.Kr + robust_gain(gains, e)


def control_torque(
    gains: ControlGains,
    Yd: np.ndarray,
    theta_hat: np.ndarray,
    e: np.ndarray,
    r: np.ndarray,
    Ke: np.ndarray,
) -> np.ndarray:
    """τ = Yd θ̂ + Kr r + Ke(e) e + (kn ρ1² + ρ2) r, eqs. (18) and (19)."""
    # Summed in place, in the order written: the same rounding, fewer arrays
    # (and ndarray.dot: the same BLAS product as @, with less dispatch).
    tau = Yd.dot(theta_hat)
    damping = gains.constant_damping  # damping_gain, without its call
    tau += (gains.Kr + robust_gain(gains, e) if damping is None else damping) * r
    tau += Ke * e
    return tau


def parameter_rate(gains: ControlGains, Yd: np.ndarray, r: np.ndarray) -> np.ndarray:
    """θ̂' = Γ Ydᵀ r, eq. (20)."""
    return gains.Gamma * r.dot(Yd)  # rᵀ Yd = (Ydᵀ r)ᵀ, without the transpose


def gain_condition_margin(gains: ControlGains, Ke: np.ndarray) -> float:
    """λmin(Ke α) − 1/(4 kn): the theorem needs it > 0 (eq. (31))."""
    return float(np.min(Ke * gains.alpha) - 1.0 / (4.0 * gains.kn))


def beta(gains: ControlGains, Ke: np.ndarray) -> float:
    """β = min{λmin(Kr), λmin(Ke α) − 1/(4 kn)}, eq. (32)."""
    return min(float(np.min(gains.Kr)), gain_condition_margin(gains, Ke))
