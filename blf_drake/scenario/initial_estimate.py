"""Where θ̂(0) comes from: theta_hat0_scale × the nominal θ, or an
identification file (``theta_hat0:``, or ``uncertainty: identified:``),
checked against the scenario's arm and regressor before anything runs; and
V(0)'s parameter term ½ θ̃(0)ᵀ Γ⁻¹ θ̃(0) for θ̂(0) from each source, which
the reports show side by side (what identifying bought).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from pydrake.multibody.plant import MultibodyPlant

from blf_drake.model.identified import IdentifiedParameters, load_identified
from blf_drake.model.regressor import JointTorqueRegressor
from blf_drake.scenario.schema import Scenario, ScenarioError


def identification_path(s: Scenario) -> tuple[str, str] | None:
    """(the field, the file's path) θ̂(0) is identified from, or None."""
    identified = "" if s.uncertainty is None else s.uncertainty.identified
    if s.theta_hat0 and identified:
        same = (
            Path(s.folder, s.theta_hat0).resolve()
            == Path(s.folder, identified).resolve()
        )
        if not same:
            raise ScenarioError(
                f"theta_hat0 = '{s.theta_hat0}' and uncertainty.identified = "
                f"'{identified}': θ̂(0) can start from one identification only"
            )
    if s.theta_hat0:
        return "theta_hat0", s.theta_hat0
    if identified:
        return "uncertainty.identified", identified
    return None


def prepare_initial_estimate(
    s: Scenario, plant: MultibodyPlant, regressor
) -> tuple[IdentifiedParameters | None, np.ndarray]:
    """(the identification θ̂(0) starts from, or None; θ̂(0) for
    ``regressor``, the scenario's). ScenarioError naming the field."""
    found = identification_path(s)
    if found is None:
        return None, s.theta_hat0_scale * regressor.parameters(
            plant.CreateDefaultContext()
        )
    field, path = found
    if s.theta_hat0_scale != 0.0:
        raise ScenarioError(
            f"theta_hat0_scale = {s.theta_hat0_scale}: θ̂(0) comes from {field} = "
            f"'{path}'; leave theta_hat0_scale out"
        )
    if s.sweep.theta_hat0_scale:
        raise ScenarioError(
            f"sweep.theta_hat0_scale = {list(s.sweep.theta_hat0_scale)}: θ̂(0) "
            f"comes from {field} = '{path}'; leave the sweep's range out"
        )
    if field == "uncertainty.identified" and s.regressor != "automatic_base":
        raise ScenarioError(
            f"uncertainty.identified = '{path}': its ellipsoid is in the base "
            f"parameters; use regressor: automatic_base (not '{s.regressor}')"
        )
    try:
        identified = load_identified(
            Path(s.folder, path), JointTorqueRegressor(plant), f"{field}"
        )
        if s.regressor == "automatic_base" and identified.base_parameter_names != list(
            regressor.parameter_names
        ):
            raise ValueError(
                f"{field} = '{path}': its base parameters are not the arm's "
                f"({len(identified.base_parameter_names)} against "
                f"{regressor.num_parameters})"
            )
        theta_hat0 = regressor.parameters(identified.context(plant))
    except ValueError as error:
        raise ScenarioError(str(error)) from None
    return identified, theta_hat0


def parameter_terms(
    regressor,
    true_context,
    nominal_context,
    theta_hat0: np.ndarray,
    Gamma: np.ndarray,
    identified: bool,
) -> dict[str, float]:
    """½ θ̃ᵀ Γ⁻¹ θ̃ at t = 0 of the true arm for θ̂(0) = the run's
    (``theta_hat0``, under ``identified`` or ``scaled``), 0 and the nominal θ."""
    theta = regressor.parameters(true_context)
    starts = {
        "identified" if identified else "scaled": theta_hat0,
        "zero": np.zeros_like(theta),
        "nominal": regressor.parameters(nominal_context),
    }
    return {
        name: float(0.5 * (theta - start) @ ((theta - start) / Gamma))
        for name, start in starts.items()
    }
