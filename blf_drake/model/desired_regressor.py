"""The desired regressor Yd(t) = Y(qd(t), qd'(t), qd''(t)) precomputed in time.

Yd depends on time only, so the controller need not compute it online:
:class:`DesiredRegressorTable` samples it once along the desired trajectory
on a uniform grid and interpolates. To build the table fast,
:func:`calc_regressor_batch` evaluates a regressor at all grid samples at
once; for :class:`~blf_drake.model.regressor.JointTorqueRegressor` it uses
:class:`~blf_drake.model.batched_regressor.BatchedJointTorqueRegressor`, a
recursive Newton–Euler regressor vectorized in numpy over the samples.

Symbols: N samples on the grid t_k = k h; n joints; p parameters; the table
row Y_k is Yd(t_k) flattened to n p entries.
"""

from __future__ import annotations

import time

import numpy as np

from blf_drake.model.batched_regressor import BatchedJointTorqueRegressor
from blf_drake.model.regressor import JointTorqueRegressor
from blf_drake.model.trajectories import DesiredTrajectory, DrakeTrajectory, SineRamp

#: Interpolation schemes of :class:`DesiredRegressorTable`.
INTERPOLATIONS = ("cubic", "linear")


class DesiredRegressorTable:
    r"""Yd(t) sampled on a grid over [0, duration], interpolated in between.

    With h the grid step, t = (k + s) h, 0 ≤ s ≤ 1, ``"cubic"`` is the C¹
    cubic Hermite interpolant

        Yd(t) ≈ h00(s) Y_k + h10(s) h Y'_k + h01(s) Y_{k+1} + h11(s) h Y'_{k+1},
        h00 = 1 − 3s² + 2s³, h10 = s − 2s² + s³, h01 = 3s² − 2s³, h11 = s³ − s²,

    with slopes Y'_k from the five-point central difference
    (Y_{k−2} − 8 Y_{k−1} + 8 Y_{k+1} − Y_{k+2}) / 12h (one-sided five-point
    formulas at the ends): both are O(h⁴), so the interpolation error is
    O(h⁴ max‖Yd⁗‖). ``"linear"`` is (1 − s) Y_k + s Y_{k+1}, O(h²). Both
    are exact at the grid points t_k, where the samples are the regressor's
    own values.

    Rows are stored as [Y_k; h Y'_k] (cubic) or Y_k (linear), one sample
    after another in one contiguous (N, 2 or 1, n p) array: a lookup reads
    samples k and k+1 as a single (4 or 2, n p) view and takes one small
    product with the weights, allocating nothing but the result.

    Evaluated on the grid (a fixed-step integrator whose step is a multiple
    of h, e.g. RK2 at 1 kHz on a 1 ms grid: every stage falls on a t_k) the
    table is Yd to rounding; between grid points (error-controlled steps)
    the measured error at h = 1 ms is below 2e-12 of max |Yd| (cubic) and
    2e-6 (linear) along the shipped scenarios' trajectories. A trajectory
    whose qd'' has kinks (a C² spline at its knots) has a kink in Yd there:
    the slopes near a knot are then first-order only.

    Parameters
    ----------
    regressor : object with ``calc(q, v, vd) -> (n, p)``.
    trajectory : the desired trajectory, ``Eval(t) -> (qd, qd', qd'')``.
    duration : the table covers [0, duration] (s).
    period : the largest grid step h (s); the step is duration / (N − 1)
        with N − 1 = ceil(duration / period).
    interpolation : ``"cubic"`` (default) or ``"linear"``.

    Attributes
    ----------
    times : (N,) the grid t_k = k h, the last one exactly ``duration``.
    step : the grid step h (s).
    duration, interpolation : as given.
    shape : (n, p), the shape of Yd.
    build_seconds : wall time the build took (sampling the trajectory and
        the regressor, and the slopes).

    Raises
    ------
    ValueError
        On calling it with t outside [0, duration]: the table never
        extrapolates.
    """

    def __init__(
        self,
        regressor,
        trajectory: DesiredTrajectory,
        duration: float,
        period: float = 1e-3,
        interpolation: str = "cubic",
    ):
        if not (np.isfinite(duration) and duration > 0):
            raise ValueError(f"duration = {duration}: must be > 0")
        if not (np.isfinite(period) and 0 < period <= duration):
            raise ValueError(f"period = {period}: must be in (0, duration]")
        if interpolation not in INTERPOLATIONS:
            raise ValueError(
                f"interpolation = '{interpolation}': choose one of "
                f"{', '.join(INTERPOLATIONS)}"
            )
        start = time.perf_counter()
        # 1e-9 keeps a duration that is a whole number of periods (10 s at
        # 1 ms, up to rounding of the quotient) at exactly that many steps.
        steps = max(1, int(np.ceil(duration / period - 1e-9)))
        self.duration = float(duration)
        self.step = self.duration / steps
        self.interpolation = interpolation
        self.times = np.arange(steps + 1) * self.step
        self.times[-1] = self.duration
        q, v, vd = sample_trajectory(trajectory, self.times)
        N, n, p = len(self.times), q.shape[1], regressor.num_parameters
        self.shape = (n, p)
        # Samples (and slopes) are written straight into the table's rows.
        self._rows = np.empty((N, 2 if interpolation == "cubic" else 1, n * p))
        out = self._rows.reshape(N, -1, n, p)[:, 0]  # a view: _rows is contiguous
        calc_regressor_batch(regressor, q, v, vd, out=out)
        if interpolation == "cubic":
            _scaled_slopes(self._rows[:, 0], out=self._rows[:, 1])
        # Row j k + i of the flat view is entry i of sample k (j rows a sample).
        self._flat = self._rows.reshape(-1, n * p)
        self._weights = np.zeros(2 * self._rows.shape[1])
        self._last_interval = N - 2
        self._last_time, self._last_value = np.nan, None
        self.build_seconds = time.perf_counter() - start

    @property
    def nbytes(self) -> int:
        """Memory the table holds, in bytes."""
        return self._rows.nbytes

    def __call__(self, t: float) -> np.ndarray:
        """Returns Yd(t), shape (n, p), read-only.

        A lookup at the time of the one before returns that array again:
        an explicit Runge–Kutta step's last stage and the next step's first
        are at the same time (half the lookups of RK2, a third of RK3's).
        """
        if t == self._last_time:
            return self._last_value
        if not 0.0 <= t <= self.duration:
            raise ValueError(
                f"t = {t!r} s is outside the desired-regressor table's range "
                f"[0, {self.duration!r}] s: build the table for the whole run"
            )
        x = t / self.step
        k = int(x)
        if k > self._last_interval:  # t = duration: the last interval, s = 1
            k = self._last_interval
        s = x - k
        w = self._weights  # reused: one call at a time (the simulator's thread)
        if len(w) == 4:
            s2 = s * s
            s3 = s2 * s
            w[0] = 1.0 - 3.0 * s2 + 2.0 * s3
            w[1] = s - 2.0 * s2 + s3
            w[2] = 3.0 * s2 - 2.0 * s3
            w[3] = s3 - s2
            rows = self._flat[2 * k : 2 * k + 4]  # Y_k, hY'_k, Y_k+1, hY'_k+1
        else:
            w[0], w[1] = 1.0 - s, s
            rows = self._flat[k : k + 2]
        Yd = w.dot(rows).reshape(self.shape)
        Yd.setflags(write=False)
        self._last_time, self._last_value = t, Yd
        return Yd

    def at(self, times: np.ndarray) -> np.ndarray:
        """Yd at each of ``times`` (N,), (N, n, p): :meth:`__call__` batched
        (the same weights; the sums may round differently, by 1e-16)."""
        times = np.asarray(times, dtype=float)
        if times.size and not (np.all(times >= 0.0) and np.all(times <= self.duration)):
            bad = times[~((times >= 0.0) & (times <= self.duration))][0]
            self(float(bad))  # raises, naming the time
        x = times / self.step
        k = np.minimum(x.astype(int), self._last_interval)
        s = (x - k)[:, None]
        j = self._rows.shape[1]
        if j == 2:
            s2 = s * s
            s3 = s2 * s
            weights = np.concatenate(
                [
                    1.0 - 3.0 * s2 + 2.0 * s3,
                    s - 2.0 * s2 + s3,
                    3.0 * s2 - 2.0 * s3,
                    s3 - s2,
                ],
                axis=1,
            )
        else:
            weights = np.concatenate([1.0 - s, s], axis=1)
        rows = self._flat[(j * k)[:, None] + np.arange(2 * j)]  # (N, 2 j, n p)
        Yd = (weights[:, None, :] @ rows)[:, 0]
        return Yd.reshape(len(times), *self.shape)


def _scaled_slopes(Y: np.ndarray, out: np.ndarray) -> None:
    """h Y'(t_k) from samples Y (N, m) by five-point differences, O(h⁴), in out.

    Central (Y_{k−2} − 8Y_{k−1} + 8Y_{k+1} − Y_{k+2}) / 12 inside; the
    one-sided five-point formulas at the two first and two last points.
    With fewer than five samples, np.gradient's second-order differences.
    """
    N = len(Y)
    if N < 5:
        out[...] = np.gradient(Y, axis=0)
        return
    # In place: these arrays are tens of MB, temporaries would dominate.
    inner = out[2:-2]
    np.subtract(Y[3:-1], Y[1:-3], out=inner)
    inner *= 8.0
    inner += Y[:-4]
    inner -= Y[4:]
    inner /= 12.0
    forward = np.array([-25.0, 48.0, -36.0, 16.0, -3.0]) / 12.0
    shifted = np.array([-3.0, -10.0, 18.0, -6.0, 1.0]) / 12.0
    out[0] = forward @ Y[:5]
    out[1] = shifted @ Y[:5]
    out[-1] = -forward @ Y[-1:-6:-1]
    out[-2] = -shifted @ Y[-1:-6:-1]


def sample_trajectory(
    trajectory: DesiredTrajectory, times: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(qd, qd', qd'') at every time, each (N, n).

    :class:`SineRamp` broadcasts over a column of times and a
    :class:`DrakeTrajectory` evaluates all times in one call per derivative;
    any other trajectory is evaluated one time at a time.
    """
    times = np.asarray(times, dtype=float)
    if isinstance(trajectory, SineRamp):
        return trajectory.Eval(times[:, None])
    if isinstance(trajectory, DrakeTrajectory):
        position = trajectory.trajectory
        return tuple(
            np.asarray(x.vector_values(times)).T
            for x in (position, position.MakeDerivative(1), position.MakeDerivative(2))
        )
    samples = [trajectory.Eval(t) for t in times]
    return tuple(np.array([s[i] for s in samples]) for i in range(3))


def calc_regressor_batch(
    regressor,
    q: np.ndarray,
    v: np.ndarray,
    vd: np.ndarray,
    out: np.ndarray | None = None,
) -> np.ndarray:
    """Y at N states (rows of q, v, vd), shape (N, n, p), written in ``out``.

    Vectorized Newton–Euler for a :class:`JointTorqueRegressor` (see
    :class:`BatchedJointTorqueRegressor`); any other regressor (the paper's
    closed form costs a few µs) is called once per state.
    """
    if isinstance(regressor, JointTorqueRegressor):
        return BatchedJointTorqueRegressor(regressor).calc(q, v, vd, out)
    Y = np.array([regressor.calc(*state) for state in zip(q, v, vd, strict=True)])
    if out is None:
        return Y
    out[...] = Y
    return out
