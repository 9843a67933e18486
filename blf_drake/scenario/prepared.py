"""A scenario checked against its arm, with its objects built: what
:func:`blf_drake.scenario.check.prepare` returns and everything else takes."""

import dataclasses
import math
import typing

import numpy as np
from pydrake.common.yaml import yaml_dump_typed
from pydrake.multibody.parsing import ModelDirectives
from pydrake.multibody.plant import MultibodyPlant

from blf_drake.analysis.chi_bound import RhoEstimate
from blf_drake.law.barriers import GainDesign
from blf_drake.law.control_law import ControlGains
from blf_drake.model.desired_regressor import DesiredRegressorTable
from blf_drake.model.identified import IdentifiedParameters
from blf_drake.model.trajectories import DrakeTrajectory, SineRamp
from blf_drake.model.true_arm import TrueArm
from blf_drake.scenario.schema import Scenario
from blf_drake.systems.diagram import MakeRegressor
from blf_drake.systems.faults import Faults
from blf_drake.systems.integrators import IntegratorSettings


@dataclasses.dataclass
class PreparedScenario:
    """A checked scenario with its objects built, ready to simulate."""

    scenario: Scenario
    trajectory: SineRamp | DrakeTrajectory
    gains: ControlGains
    designs: dict[str, GainDesign]
    integrator: IntegratorSettings
    q0: np.ndarray
    v0: np.ndarray
    #: The arm, for analysis: its default parameters are the nominal ones;
    #: those of the arm simulated are ``true_arm`` (see true_segments).
    plant: MultibodyPlant | None = None
    #: How ρ1, ρ2 were estimated, for ``rho: auto``.
    rho_estimate: RhoEstimate | None = None
    #: The gains of the baseline designs (those not in ``designs``).
    baselines: dict[str, typing.Any] = dataclasses.field(default_factory=dict)
    #: controller.Delta.
    Delta: np.ndarray | None = None
    #: controller.sample_period (0: continuous time).
    sample_period: float = 0.0
    #: Per design, a note for its report (e.g. the nominal model's fallback).
    notes: dict[str, str] = dataclasses.field(default_factory=dict)
    #: Measurement noise and torque limits (none by default).
    faults: Faults = dataclasses.field(default_factory=Faults)
    #: How the simulated arm differs from the nominal one (not by default).
    true_arm: TrueArm = dataclasses.field(default_factory=TrueArm)

    #: θ̂(0) for the scenario's regressor (theta_hat0_scale × the nominal θ,
    #: or the identification's; :mod:`.initial_estimate`).
    theta_hat0: np.ndarray | None = None
    #: The identification θ̂(0) starts from (None: theta_hat0_scale).
    identified: IdentifiedParameters | None = None

    #: Yd tables already built, by the duration they cover.
    _tables: dict = dataclasses.field(default_factory=dict, repr=False)
    #: The certificate over the ``uncertainty:`` set, once computed
    #: (:func:`blf_drake.scenario.uncertainty.certify_scenario`).
    _certificates: dict = dataclasses.field(default_factory=dict, repr=False)
    #: The loop linearized along the trajectory and its eigenvalues, once
    #: computed (:func:`blf_drake.scenario.stiffness.predict_steps`).
    _loop_rates: dict = dataclasses.field(default_factory=dict, repr=False)

    def true_segments(self, duration: float = math.inf) -> list:
        """[(t_k, context of ``plant``)]: the true parameters from each t_k on
        (:meth:`blf_drake.model.true_arm.TrueArm.segments`). Every change by default:
        one at or after a run's end has no sample after it (the sample at
        t_k is the one before the change), so it changes no analysis."""
        return self.true_arm.segments(self.plant, duration)

    def desired_regressor(self, duration: float) -> DesiredRegressorTable | None:
        """The Yd table for runs up to ``duration`` (None in online mode)."""
        if self.scenario.simulator.desired_regressor != "table":
            return None
        for covered, table in self._tables.items():
            if covered >= duration:
                return table
        regressor = MakeRegressor(self.plant, self.scenario.regressor)
        table = DesiredRegressorTable(regressor, self.trajectory, duration)
        self._tables[duration] = table
        return table

    def same_model(self, scenario: Scenario) -> bool:
        """Whether ``scenario`` has this one's arm, regressor, trajectory,
        controller, duration and way of computing Yd: what the plant, the ρ
        estimate and the Yd tables follow from (see ``prepare(like=...)``)."""
        return _model_fields(self.scenario) == _model_fields(scenario)

    def share_tables(self, other: "PreparedScenario") -> None:
        """Uses (and adds to) ``other``'s Yd tables and loop rates: for a
        scenario of the same model (:meth:`same_model`)."""
        if not other.same_model(self.scenario):
            raise ValueError(
                f"scenario {self.scenario.name} has another model than "
                f"{other.scenario.name}: its Yd tables are its own"
            )
        self._tables = other._tables
        self._loop_rates = other._loop_rates

    @property
    def design_names(self) -> list[str]:
        """Every design, gain designs and baselines, in the scenario's order."""
        return list(self.scenario.controller.designs)


def _model_fields(s: Scenario) -> tuple:
    # Drake's ModelDirective has no ==: the directives compare as their YAML.
    directives = yaml_dump_typed(ModelDirectives(directives=s.directives))
    return (
        s.arm,
        directives,
        s.package_map,
        s.folder,
        s.regressor,
        s.trajectory,
        s.controller,
        s.duration,
        s.simulator.desired_regressor,
    )
