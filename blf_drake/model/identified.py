"""An identification's result file (a contract), read back: θ̂(0) for a
scenario and the ellipsoid for a certificate.

Written by ``python -m blf_drake identify --write OUT.json``
(:mod:`blf_drake.identification`). Its keys, :data:`IDENTIFICATION_KEYS`:

- ``theta_full``: the physically consistent estimate of the full
  parameters, in :class:`~blf_drake.model.regressor.JointTorqueRegressor`'s
  full column order (``full_parameter_names``);
- ``theta_base``, ``base_parameter_names``: the same estimate's base
  parameters θ_b = T θ (the regressor with ``base=True``);
- ``covariance``: of the least-squares base parameters, from the residual;
- ``ellipsoid``: {``confidence``, ``chi2``, ``centre``, ``shape``}, the set
  {θ_b : (θ_b − centre)ᵀ shape⁻¹ (θ_b − centre) ≤ 1};
- ``torque_rms``: per joint name {``absolute``, ``relative``, ``unfiltered``}
  on the held-out samples;
- ``condition_number``: of the stacked base regressor, unit columns;
- ``bodies``: per body name {``min_pseudo_inertia_eigenvalue``,
  ``physically_valid``};
- ``least_squares``: plain least squares for comparison (its
  ``theta_base``, ``theta_full`` nearest the nominal model, ``bodies``,
  ``torque_rms``).
"""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.framework import Context

from blf_drake.model.full_parameters import write_full_parameters

#: The keys of an identification file (a contract).
IDENTIFICATION_KEYS = (
    "format",
    "arm",
    "full_parameter_names",
    "theta_full",
    "theta_base",
    "base_parameter_names",
    "covariance",
    "ellipsoid",
    "torque_rms",
    "condition_number",
    "bodies",
    "least_squares",
)
IDENTIFICATION_FORMAT = "blf_drake.identification/1"
#: Larger files are not read (an identification of a 100-body arm is < 10 MB).
MAX_BYTES = 64 * 2**20


@dataclasses.dataclass
class IdentifiedParameters:
    """What a scenario takes from an identification file."""

    path: str
    theta_full: np.ndarray
    theta_base: np.ndarray
    base_parameter_names: list[str]
    #: (centre, shape, confidence) of the base parameters' ellipsoid.
    ellipsoid_centre: np.ndarray
    ellipsoid_shape: np.ndarray
    confidence: float

    def context(self, plant: MultibodyPlant) -> Context:
        """A context of ``plant`` (the arm identified) holding θ_full."""
        context = plant.CreateDefaultContext()
        write_full_parameters(plant, context, self.theta_full)
        return context


def load_identified(path: str | Path, regressor, where: str) -> IdentifiedParameters:
    """Reads and checks ``path`` against the full ``regressor`` of the arm
    (ValueError naming ``where``, the file and the key at fault)."""
    path = Path(path)
    if not path.is_file():
        raise ValueError(f"{where} = '{path}': no such file")
    if path.stat().st_size > MAX_BYTES:
        raise ValueError(f"{where} = '{path}': larger than {MAX_BYTES >> 20} MiB")
    try:
        data = json.loads(path.read_text(), parse_constant=_no_constant)
    except (ValueError, UnicodeDecodeError) as error:
        raise ValueError(f"{where} = '{path}': not JSON ({error})") from None
    if not isinstance(data, dict):
        raise ValueError(f"{where} = '{path}': not an identification (a JSON object)")
    missing = [key for key in IDENTIFICATION_KEYS if key not in data]
    if missing:
        raise ValueError(f"{where} = '{path}': no key '{missing[0]}'")
    if data["format"] != IDENTIFICATION_FORMAT:
        raise ValueError(
            f"{where} = '{path}': format {data['format']!r}, expected "
            f"{IDENTIFICATION_FORMAT!r}"
        )
    names = regressor.full_parameter_names
    if data["full_parameter_names"] != names:
        raise ValueError(
            f"{where} = '{path}': identified on another arm (its "
            f"{len(data['full_parameter_names'])} full parameters are not this "
            f"arm's {len(names)}, e.g. {names[0]})"
        )
    theta = _vector(data["theta_full"], len(names), f"{where} = '{path}': theta_full")
    r = len(data["base_parameter_names"])
    ellipsoid = data["ellipsoid"]
    if not isinstance(ellipsoid, dict) or not {"centre", "shape", "confidence"} <= set(
        ellipsoid
    ):
        raise ValueError(
            f"{where} = '{path}': ellipsoid needs centre, shape, confidence"
        )
    shape = np.array(ellipsoid["shape"], dtype=float)
    if shape.shape != (r, r) or not np.all(np.isfinite(shape)):
        raise ValueError(
            f"{where} = '{path}': ellipsoid.shape must be {r} x {r}, finite"
        )
    return IdentifiedParameters(
        str(path),
        theta,
        _vector(data["theta_base"], r, f"{where} = '{path}': theta_base"),
        list(data["base_parameter_names"]),
        _vector(ellipsoid["centre"], r, f"{where} = '{path}': ellipsoid.centre"),
        shape,
        float(ellipsoid["confidence"]),
    )


def _vector(values, size: int, where: str) -> np.ndarray:
    try:
        x = np.array(values, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{where}: not a list of numbers") from None
    if x.shape != (size,):
        raise ValueError(f"{where}: {x.size} values, expected {size}")
    if not np.all(np.isfinite(x)):
        raise ValueError(f"{where}: every value must be finite")
    return x


def _no_constant(name: str):
    raise ValueError(f"{name} is not a number JSON allows")
