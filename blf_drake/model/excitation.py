"""An excitation trajectory for identification: a finite Fourier series per
joint (Swevers, Ganseman, Tükel, De Schutter, Van Brussel 1997, "Optimal
robot excitation and identification", IEEE Trans. Robot. Autom. 13(5)):

    q_i(t) = q0_i + Σ_{l=1..L} (a_il / (ω_f l)) sin(ω_f l t)
                           − (b_il / (ω_f l)) cos(ω_f l t),

period T = 2π/ω_f, so that

    q_i'(t)  = Σ_l a_il cos(ω_f l t) + b_il sin(ω_f l t),
    q_i''(t) = Σ_l ω_f l (−a_il sin(ω_f l t) + b_il cos(ω_f l t)).

It starts at rest at the pose ``start``: q'(0) = Σ_l a_il = 0,
q''(0) = ω_f Σ_l l b_il = 0 (:func:`rest_constraints`), and q0_i =
start_i + Σ_l b_il / (ω_f l), so q(0) = start. Those are linear in the
coefficients and leave the series exactly periodic: every period repeats
the first, which lets the data of an identification run be averaged over
periods. The coefficients are chosen by
:mod:`blf_drake.model.excitation_design`, or given.
"""

from __future__ import annotations

import numpy as np


def fourier_basis(
    times: np.ndarray, period: float, harmonics: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(P, V, A), each (K, 2L): for the coefficients x_i = [a_i1..a_iL,
    b_i1..b_iL] of joint i, q_i(t_k) − q_i(0) = P[k] x_i, q_i'(t_k) =
    V[k] x_i and q_i''(t_k) = A[k] x_i, at the K ``times``."""
    t = np.asarray(times, dtype=float).reshape(-1, 1)
    w = (2.0 * np.pi / period) * np.arange(1, harmonics + 1)
    s, c = np.sin(w * t), np.cos(w * t)
    P = np.hstack([s / w, (1.0 - c) / w])
    V = np.hstack([c, s])
    A = np.hstack([-w * s, w * c])
    return P, V, A


def rest_constraints(period: float, harmonics: int) -> np.ndarray:
    """C (2, 2L) with C x_i = (q_i'(0), q_i''(0)): at rest at t = 0 iff
    C x_i = 0, i.e. Σ_l a_il = 0 and Σ_l l b_il = 0."""
    _, V, A = fourier_basis(np.zeros(1), period, harmonics)
    return np.vstack([V, A])


class FourierExcitation:
    """The series above, with exact derivatives; any ``Eval``-taking part
    of blf_drake (the trajectory source, the Yd table, the limit check)
    takes it.

    Parameters
    ----------
    coefficients : (n, 2L), row i = [a_i1, …, a_iL, b_i1, …, b_iL] (a in
        rad/s, b in rad/s; m/s for a prismatic joint).
    period : T in s (ω_f = 2π/T).
    start : q(0), one per joint.

    Attributes
    ----------
    offset : q0, the pose the series moves about (its mean over a period).
    condition_number : cond of the column-scaled base regressor stacked over
        a period (:func:`blf_drake.model.excitation_design.condition_number`),
        where the design computed it; else None.
    """

    def __init__(self, coefficients, period: float, start):
        self.coefficients = np.array(coefficients, dtype=float, ndmin=2)
        self.num_joints, twice = self.coefficients.shape
        self.harmonics = twice // 2
        if twice != 2 * self.harmonics or self.harmonics < 1:
            raise ValueError(
                f"coefficients: each row needs 2L entries (a_1..a_L, b_1..b_L), "
                f"not {twice}"
            )
        self.period = float(period)
        self.start = np.broadcast_to(
            np.asarray(start, dtype=float), (self.num_joints,)
        ).copy()
        w = (2.0 * np.pi / self.period) * np.arange(1, self.harmonics + 1)
        self.offset = self.start + self.coefficients[:, self.harmonics :] @ (1.0 / w)
        self.condition_number: float | None = None

    def Eval(self, t) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(q, q', q'') at ``t``: (n,) each for one time; (N, n) each for a
        column (N, 1) or a vector (N,) of times."""
        times = np.asarray(t, dtype=float)
        P, V, A = fourier_basis(times, self.period, self.harmonics)
        X = self.coefficients.T
        q, v, a = self.start + P @ X, V @ X, A @ X
        if times.ndim == 0:
            return q[0], v[0], a[0]
        return q, v, a
