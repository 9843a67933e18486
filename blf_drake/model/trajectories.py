"""Desired trajectories: qd, qd' and qd'' at any time.

The controller needs qd'' as well as (qd, qd'): the desired regressor
Yd = Y(qd, qd', qd'') is part of the torque. A desired trajectory here is any
object with ``num_joints`` and ``Eval(t) -> (qd, qd', qd'')``; two kinds ship:

- :class:`SineRamp`: qd_i(t) = o_i + a_i sin(w_i t)(1 − exp(−b t³)), with
  exact derivatives (the classic test trajectory of this literature, about
  a pose o; the ramp makes qd(0) = o, qd'(0) = qd''(0) = 0);
- :class:`DrakeTrajectory`: any Drake ``Trajectory`` (e.g. a
  ``PiecewisePolynomial``), differentiated by Drake.

:class:`blf_drake.systems.trajectory_source.DesiredTrajectorySource` wraps
either as a LeafSystem.
"""

from __future__ import annotations

from typing import Protocol

import numpy as np
from pydrake.trajectories import PiecewisePolynomial, Trajectory


class DesiredTrajectory(Protocol):
    num_joints: int

    def Eval(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]: ...


class SineRamp:
    """qd_i(t) = o_i + a_i sin(w_i t) (1 − exp(−b t³)) and its two derivatives.

    Parameters
    ----------
    amplitude : a_i in rad (or m for a prismatic joint), one per joint.
    frequency : w_i in rad/s, one per joint or one for all.
    ramp : b in 1/s³, > 0.
    offset : o_i, the pose the arm moves about, one per joint or one for all
        (default 0).
    """

    def __init__(self, amplitude, frequency, ramp: float, offset=0.0):
        self.amplitude = np.asarray(amplitude, dtype=float).copy()
        self.num_joints = self.amplitude.size
        self.frequency = np.broadcast_to(
            np.asarray(frequency, dtype=float), self.amplitude.shape
        ).copy()
        self.offset = np.broadcast_to(
            np.asarray(offset, dtype=float), self.amplitude.shape
        ).copy()
        self.ramp = float(ramp)
        self._aw = self.amplitude * self.frequency
        self._w2 = self.frequency**2

    def Eval(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        a, w, b = self.amplitude, self.frequency, self.ramp
        # The ramp h = 1 − exp(−b t³) and its derivatives are scalars for one
        # t; the rest is few array operations (this runs at every evaluation).
        # A column of times (N, 1) broadcasts to (N, n) rows.
        g = np.exp(-b * t**3)
        h = 1.0 - g
        h1 = 3.0 * b * t * t * g
        h2 = (6.0 * b * t - 9.0 * b * b * t**4) * g
        a_sin = a * np.sin(w * t)
        aw_cos = self._aw * np.cos(w * t)
        q = self.offset + a_sin * h
        qd = aw_cos * h + a_sin * h1
        qdd = a_sin * (h2 - self._w2 * h) + aw_cos * (2.0 * h1)
        return q, qd, qdd


class DrakeTrajectory:
    """Adapts a Drake ``Trajectory`` with n rows and one column."""

    def __init__(self, trajectory: Trajectory):
        if trajectory.cols() != 1:
            raise ValueError(
                f"a desired trajectory must be a column vector, not "
                f"{trajectory.rows()}x{trajectory.cols()}"
            )
        self.trajectory = trajectory
        self.num_joints = trajectory.rows()
        self._velocity = trajectory.MakeDerivative(1)
        self._acceleration = trajectory.MakeDerivative(2)

    def Eval(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        return (
            self.trajectory.value(t)[:, 0],
            self._velocity.value(t)[:, 0],
            self._acceleration.value(t)[:, 0],
        )


def cubic_through_knots(times, positions) -> PiecewisePolynomial:
    """A C² cubic spline through knots with zero velocity at both ends.

    ``positions`` is (num_knots, n). Drake's
    ``CubicWithContinuousSecondDerivatives`` makes qd'' continuous, which the
    desired regressor needs (a jump in qd'' is a jump in τ).
    """
    times = np.asarray(times, dtype=float)
    positions = np.asarray(positions, dtype=float)
    n = positions.shape[1]
    return PiecewisePolynomial.CubicWithContinuousSecondDerivatives(
        times, positions.T, np.zeros(n), np.zeros(n)
    )
