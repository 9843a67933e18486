"""The stacked regression a set of logs gives: W θ_b = y, split into the
samples fitted and the samples held out.

Each log is filtered (:mod:`.filtering`), the full regressor evaluated at
its filtered states, H applied to τ and to every column alike, and the kept
samples stacked. Blocks of :data:`HOLDOUT_BLOCK` seconds alternate: every
:data:`HOLDOUT_EVERY`-th block is held out (to measure the fit on states it
did not see), the others are fitted; blocks interleave so that both sets
cover the whole motion.

A sensor's torque (``torque: sensor``) is link-side: the reflected rotor
inertia I_r v̇ is not in it. The nominal model's I_r v̇ is added to it, so
that it stands for the applied torque, and the reflected inertias stay
nominal (:mod:`.consistent` holds them there).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from blf_drake.identification.filtering import (
    FilterSettings,
    ZeroPhaseFilter,
    sample_interval,
)
from blf_drake.model.batched_regressor import BatchedJointTorqueRegressor
from blf_drake.model.regressor import JointTorqueRegressor

#: Seconds per block of the held-out split, and which block is held out.
HOLDOUT_BLOCK = 1.0
HOLDOUT_EVERY = 5
#: Samples per cut-off period of the grid the regressor is evaluated on.
COARSE_RATE = 20


@dataclasses.dataclass
class StackedSamples:
    """Rows of the full regressor and of τ, (K, n, p) and (K, n), fitted
    and held out; ``raw_tau_test``: τ unfiltered at the held-out samples."""

    Y_fit: np.ndarray
    tau_fit: np.ndarray
    Y_test: np.ndarray
    tau_test: np.ndarray
    raw_tau_test: np.ndarray
    #: The held-out samples' times, and which log each is from.
    t_test: np.ndarray
    log_test: np.ndarray
    #: Samples per log (all of it) and the sensor logs' count.
    samples: int
    sensor_logs: int


def stack_logs(
    logs: list,
    regressor: JointTorqueRegressor,
    nominal_theta: np.ndarray,
    settings: FilterSettings,
) -> StackedSamples:
    """The samples of ``logs`` (objects with ``t``, ``q``, ``v``, ``tau``,
    ``torque``) on the full ``regressor``; ``nominal_theta`` its θ of the
    nominal arm (a sensor log's I_r). ValueError for a log too short for
    the filter."""
    batched = BatchedJointTorqueRegressor(regressor)
    reflected = _reflected_columns(regressor)
    parts = {
        key: [] for key in ("Y_fit", "tau_fit", "Y_test", "tau_test", "raw", "t", "log")
    }
    samples = sensors = 0
    for k, log in enumerate(logs):
        where = f"log {k + 1}" if len(logs) > 1 else "log"
        h = sample_interval(log.t, where)
        H = ZeroPhaseFilter(settings, h)
        # The filtered signals carry nothing above the cut-off: Y is
        # evaluated on a grid of about COARSE_RATE samples per cut-off period.
        step = max(1, int(1.0 / (COARSE_RATE * settings.cutoff * h)))
        H2 = ZeroPhaseFilter(settings, h * step)
        N = len(log.t)
        edge = -(-H.edge // step) + H2.edge  # both filters' edges, coarse samples
        needed = step * (2 * edge + 20 * H2.step)
        if N < needed:
            raise ValueError(
                f"{where}: {N} samples ({N * h:.3g} s); a cut-off of "
                f"{settings.cutoff:g} Hz needs {needed} ({needed * h:.3g} s): "
                "log a longer run"
            )
        coarse = slice(None, None, step)
        q, v = H(log.q)[coarse], H(log.v)[coarse]
        vd = H.derivative(log.v)[coarse]
        tau = H(log.tau)[coarse]
        Y = batched.calc(q, v, vd)
        if log.torque == "sensor":
            sensors += 1
            tau = tau + Y[:, :, reflected] @ nominal_theta[reflected]
        # Parallel filtering: H once more on τ and on every column of Y.
        M = len(q)
        kept = np.arange(edge, M - edge, H2.step)
        Y, tau = H2(Y)[kept], H2(tau)[kept]
        t = log.t[coarse][kept]
        raw = log.tau[coarse][kept]
        block = np.floor((t - log.t[0]) / HOLDOUT_BLOCK).astype(int)
        test = block % HOLDOUT_EVERY == HOLDOUT_EVERY - 1
        parts["Y_fit"].append(Y[~test])
        parts["tau_fit"].append(tau[~test])
        parts["Y_test"].append(Y[test])
        parts["tau_test"].append(tau[test])
        parts["raw"].append(raw[test])
        parts["t"].append(t[test])
        parts["log"].append(np.full(int(test.sum()), k))
        samples += N
    stacked = {key: np.concatenate(value) for key, value in parts.items()}
    if not len(stacked["Y_test"]):
        raise ValueError(
            f"the logs are too short to hold out a {HOLDOUT_BLOCK:g} s block in "
            f"every {HOLDOUT_EVERY}: log {HOLDOUT_EVERY * HOLDOUT_BLOCK:g} s or more"
        )
    return StackedSamples(
        stacked["Y_fit"],
        stacked["tau_fit"],
        stacked["Y_test"],
        stacked["tau_test"],
        stacked["raw"],
        stacked["t"],
        stacked["log"],
        samples,
        sensors,
    )


def _reflected_columns(regressor: JointTorqueRegressor) -> np.ndarray:
    """The full columns of the joints' reflected inertias."""
    start = 10 * len(regressor.bodies) + len(regressor.joints)
    return np.arange(start, start + len(regressor.joints))
