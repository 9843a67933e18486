"""Identification from logged runs: the base parameters by weighted least
squares and the full parameters, physically consistent, by an SDP
(:mod:`.samples`, :mod:`.least_squares`, :mod:`.consistent`), with what a
user needs to trust them: held-out torque RMS, the condition number, each
body's smallest pseudo-inertia eigenvalue and Drake's own validity check.
"""

from __future__ import annotations

import dataclasses
import time

import numpy as np
from pydrake.multibody.plant import MultibodyPlant
from threadpoolctl import threadpool_limits

from blf_drake.identification.consistent import (
    PRIOR_WEIGHT,
    consistent_estimate,
    nearest_full,
    parameter_scales,
)
from blf_drake.identification.filtering import FilterSettings
from blf_drake.identification.least_squares import (
    CONFIDENCE,
    LeastSquaresFit,
    weighted_least_squares,
)
from blf_drake.identification.samples import StackedSamples, stack_logs
from blf_drake.model.full_parameters import (
    BODY_PARAMETERS,
    body_is_physically_valid,
    smallest_pseudo_inertia_eigenvalue,
)
from blf_drake.model.identified import IDENTIFICATION_FORMAT
from blf_drake.model.limits import velocity_joint_names
from blf_drake.model.regressor import JointTorqueRegressor


@dataclasses.dataclass(frozen=True)
class IdentificationSettings:
    """``cutoff`` [Hz] and ``decimation`` of the filter
    (:class:`.filtering.FilterSettings`); ``prior_weight`` of the pull
    toward the nominal model (:mod:`.consistent`); ``confidence`` of the
    ellipsoid."""

    cutoff: float = FilterSettings.cutoff
    decimation: int = FilterSettings.decimation
    prior_weight: float = PRIOR_WEIGHT
    confidence: float = CONFIDENCE

    def filter(self) -> FilterSettings:
        return FilterSettings(self.cutoff, self.decimation)


@dataclasses.dataclass
class Identification:
    """An identification's estimates and checks; :meth:`json` is the file."""

    arm: str
    full: JointTorqueRegressor
    base: JointTorqueRegressor
    theta_full: np.ndarray
    theta_base: np.ndarray
    least_squares: LeastSquaresFit
    least_squares_full: np.ndarray
    samples: StackedSamples
    settings: IdentificationSettings
    time_s: float

    def predicted_test_torque(self, theta_base: np.ndarray | None = None) -> np.ndarray:
        """Y_b θ_b at the held-out samples (K, n), the consistent θ_b by default."""
        theta_b = self.theta_base if theta_base is None else theta_base
        return self._test_rows() @ theta_b

    def _test_rows(self) -> np.ndarray:
        return self.samples.Y_test[:, :, self.base.columns]

    def torque_rms(self, theta_base: np.ndarray | None = None) -> dict:
        """Per joint: the held-out RMS of τ − Y_b θ_b against the filtered τ
        (``absolute``, and ``relative`` to that τ's RMS), and against the
        unfiltered τ (``unfiltered``)."""
        predicted = self.predicted_test_torque(theta_base)
        tau, raw = self.samples.tau_test, self.samples.raw_tau_test
        absolute = np.sqrt(np.mean((predicted - tau) ** 2, axis=0))
        scale = np.sqrt(np.mean(tau**2, axis=0))
        unfiltered = np.sqrt(np.mean((predicted - raw) ** 2, axis=0))
        names = velocity_joint_names(self.full.plant)
        return {
            name: {
                "absolute": float(a),
                "relative": float(a / s) if s > 0 else None,
                "unfiltered": float(u),
            }
            for name, a, s, u in zip(names, absolute, scale, unfiltered, strict=True)
        }

    def bodies(self, theta_full: np.ndarray | None = None) -> dict:
        """Per body: λ_min of its pseudo-inertia and Drake's validity."""
        theta = self.theta_full if theta_full is None else theta_full
        report = {}
        for k, body in enumerate(self.full.bodies):
            block = theta[BODY_PARAMETERS * k : BODY_PARAMETERS * (k + 1)]
            report[body.name()] = {
                "min_pseudo_inertia_eigenvalue": smallest_pseudo_inertia_eigenvalue(
                    block
                ),
                "physically_valid": body_is_physically_valid(block),
            }
        return report

    def json(self) -> dict:
        ls = self.least_squares
        return {
            "format": IDENTIFICATION_FORMAT,
            "arm": self.arm,
            "full_parameter_names": self.full.full_parameter_names,
            "theta_full": self.theta_full.tolist(),
            "theta_base": self.theta_base.tolist(),
            "base_parameter_names": list(self.base.parameter_names),
            "covariance": ls.covariance.tolist(),
            "covariance_inflation": ls.covariance_inflation,
            "ellipsoid": ls.ellipsoid(self.settings.confidence),
            "torque_rms": self.torque_rms(),
            "condition_number": ls.condition_number,
            "bodies": self.bodies(),
            "least_squares": {
                "theta_base": ls.theta_base.tolist(),
                "theta_full": self.least_squares_full.tolist(),
                "bodies": self.bodies(self.least_squares_full),
                "torque_rms": self.torque_rms(ls.theta_base),
            },
            "samples": {
                "logged": self.samples.samples,
                "fitted": len(self.samples.tau_fit),
                "held_out": len(self.samples.tau_test),
                "sensor_logs": self.samples.sensor_logs,
            },
            "settings": dataclasses.asdict(self.settings),
            "time_s": self.time_s,
        }


def identify(
    logs: list,
    plant: MultibodyPlant,
    settings: IdentificationSettings = IdentificationSettings(),
    *,
    arm: str = "",
    base: JointTorqueRegressor | None = None,
) -> Identification:
    """Identifies ``plant``'s parameters from ``logs`` (objects with ``t``,
    ``q``, ``v``, ``tau``, ``torque``: :class:`blf_drake.model.run_log.RunLog`),
    checked against the plant by the caller. The plant's default parameters
    are the nominal ones (the prior, and a sensor log's reflected inertias).
    ``base``: the plant's base regressor, if already built."""
    # One BLAS thread: the fit's matrices (10⁴ × 10² at most) gain nothing
    # from two, and on a loaded 2-core machine OpenBLAS's waiting threads
    # made the same fit 11x slower (6.4 s against 0.58 s on the iiwa14).
    with threadpool_limits(limits=1, user_api="blas"):
        return _identify(logs, plant, settings, arm, base)


def _identify(logs, plant, settings, arm, base) -> Identification:
    start = time.perf_counter()
    full = JointTorqueRegressor(plant)
    base = base or JointTorqueRegressor(plant, base=True)
    nominal = full.parameters(plant.CreateDefaultContext())
    samples = stack_logs(logs, full, nominal, settings.filter())
    columns, T = base.columns, base.theta_map
    Y_fit = samples.Y_fit[:, :, columns]
    ls = weighted_least_squares(
        Y_fit, samples.tau_fit, list(base.parameter_names), samples.samples
    )
    bodies, joints = len(full.bodies), len(full.joints)
    theta_full = consistent_estimate(
        ls.R,
        ls.projected_torque,
        T,
        nominal,
        bodies,
        joints,
        prior_weight=settings.prior_weight,
        fixed_reflected=samples.sensor_logs > 0,
    )
    ls_full = nearest_full(
        ls.theta_base, T, nominal, parameter_scales(nominal, bodies, joints)
    )
    return Identification(
        arm,
        full,
        base,
        theta_full,
        T @ theta_full,
        ls,
        ls_full,
        samples,
        settings,
        time.perf_counter() - start,
    )
