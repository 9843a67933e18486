"""Checking a loaded scenario against its arm, before anything runs.

:func:`prepare` checks every value of a scenario (loaded by
:mod:`blf_drake.scenario.loading`) and builds its objects: the arm's plant,
the trajectory, the gains of every design, the faults and the true arm.
Errors are :class:`~blf_drake.scenario.schema.ScenarioError`, naming the
field and value.
Besides each value on its own it refuses what would make a run hurt: a
non-physical arm (:mod:`.physical`), a run past its budgets or an accuracy
that cannot resolve the bound (:mod:`.budgets`). The parts are checked in
:mod:`.parts`.
"""

import numpy as np

from blf_drake.analysis.chi_bound import estimate_rho
from blf_drake.law.barriers import BARRIER_CAP_MARGIN, GAIN_DESIGNS, make_gain_design
from blf_drake.law.control_law import ControlGains, check_vector
from blf_drake.model import limits
from blf_drake.scenario.budgets import check_accuracy, check_scenario_budgets
from blf_drake.scenario.hardware_check import check_hardware
from blf_drake.scenario.initial_estimate import prepare_initial_estimate
from blf_drake.scenario.overflow import (
    check_initial_estimate_finite,
    check_trajectory_finite,
)
from blf_drake.scenario.parts import (
    make_trajectory,
    prepare_baselines,
    prepare_faults,
    prepare_true_arm,
)
from blf_drake.scenario.physical import check_mass_matrix, make_plant
from blf_drake.scenario.prepared import PreparedScenario
from blf_drake.scenario.schema import (
    DESIGN_KEYS,
    DESIRED_REGRESSORS,
    REGRESSORS,
    ControllerConfig,
    DesignConfig,
    Scenario,
    ScenarioError,
    SimulatorSettingsConfig,
    SweepConfig,
)
from blf_drake.scenario.shape import check_types, yaml_fields
from blf_drake.scenario.uncertainty import (
    RHO_ARMS,
    adopt_box,
    initial_states,
    plant_box,
)
from blf_drake.scenario.values import checked, finite_number
from blf_drake.systems.baselines import BASELINES
from blf_drake.systems.diagram import MakeRegressor
from blf_drake.systems.integrators import IntegratorSettings, integration_schemes


def prepare(
    scenario: Scenario, *, like: PreparedScenario | None = None
) -> PreparedScenario:
    """Checks every value of ``scenario`` against its arm; builds its objects.

    Loads the arm model (to learn n and p) but simulates nothing. Every
    error, a wrong type set in Python included, is a ScenarioError.

    ``like``: a scenario prepared before. Where ``scenario`` has the same arm,
    regressor, trajectory, controller and duration
    (:meth:`PreparedScenario.same_model`; e.g. a sweep's draw of it, which
    changes the initial state, θ̂(0) and the true arm only), its plant, ρ
    estimate and Yd tables are used, not built again: they follow from
    those alone. Otherwise ``like`` is ignored.
    """
    check_types(scenario)
    s = scenario
    finite_number("duration", s.duration, positive=True)
    finite_number("theta_hat0_scale", s.theta_hat0_scale)
    if s.regressor not in REGRESSORS:
        raise ScenarioError(
            f"regressor = '{s.regressor}': choose one of {', '.join(REGRESSORS)}"
        )
    c = s.controller
    _check_design_names(c)
    integrator = _integrator_settings(s.simulator)
    sample_period = _sample_period(c)
    check_sweep(s.sweep)
    check_hardware(s.hardware, s.folder)

    if like is not None and not isinstance(like, PreparedScenario):
        raise ScenarioError(
            f"like = {like!r}: must be a scenario prepare() returned, or None"
        )
    reused = like if like is not None and like.same_model(s) else None
    plant = make_plant(s.arm_source()) if reused is None else reused.plant
    n = plant.num_velocities()
    regressor = checked(MakeRegressor, plant, s.regressor)
    p = regressor.num_parameters
    identified, theta_hat0 = prepare_initial_estimate(s, plant, regressor)

    def vector(name, value, size, **kw):
        return checked(check_vector, name, value, size, **kw)

    faults = prepare_faults(s.faults, plant, vector)
    # Before anything sized by the duration (the Yd table, the limit checks).
    check_scenario_budgets(s, integrator, plant, p, s.duration, faults, sample_period)
    # A scenario prepared like another keeps its trajectory, which the Yd
    # tables shared are of: an excitation starts at the initial state, which
    # a sweep's draw changes (its error is drawn about that qd(0)).
    trajectory = (
        reused.trajectory
        if reused is not None
        else make_trajectory(
            s.trajectory, n, vector, s.duration, s.folder, plant, s.initial_state.q
        )
    )
    q0 = vector("initial_state.q", s.initial_state.q, n, positive=False)
    v0 = vector("initial_state.v", s.initial_state.v, n, positive=False)
    check_mass_matrix(plant, q0, s.arm_source())
    checked(limits.check_initial_position, plant, q0)
    checked(limits.check_trajectory_limits, plant, trajectory, s.duration)
    checked(limits.check_initial_velocity, plant, v0)
    if reused is None:
        check_trajectory_finite(plant, trajectory, s.duration)
    Delta = vector("controller.Delta", c.Delta, n)
    checked(limits.check_error_bounds, plant, Delta)
    check_accuracy(integrator, Delta)
    Gamma = vector("controller.Gamma", c.Gamma, p if len(c.Gamma) != 1 else 1)
    check_initial_estimate_finite(
        f"theta_hat0_scale = {s.theta_hat0_scale:g}"
        if identified is None
        else "theta_hat0",
        regressor.parameters(plant.CreateDefaultContext()),
        theta_hat0,
        Gamma,
    )
    alpha = vector("controller.alpha", c.alpha, n)
    kn = vector("controller.kn", [c.kn], 1)[0]
    rho_estimate = None
    # The uncertainty: set's values, before anything runs; made once.
    box = None if s.uncertainty is None else plant_box(plant, s.uncertainty)
    # Checked whether or not rho is 'auto'.
    r_max = finite_number("controller.rho_r_max", c.rho_r_max, positive=True)
    margin = finite_number("controller.rho_margin", c.rho_margin, positive=True)
    if margin < 1.0:
        raise ScenarioError(f"controller.rho_margin = {margin}: must be >= 1")
    if c.rho == "auto":
        rho_estimate = (
            reused.rho_estimate
            if reused is not None
            else estimate_rho(
                plant,
                trajectory,
                Delta,
                alpha,
                kn,
                s.duration,
                r_max=r_max,
                margin=margin,
                # With a set of arms, ρ covers the set's corners, not the
                # nominal arm alone.
                arms=None if box is None else box.physical_corners(RHO_ARMS),
            )
        )
        rho1 = [rho_estimate.rho1, 0.0]
        rho2 = [rho_estimate.rho2, 0.0]
    elif c.rho == "":
        rho1 = vector("controller.rho1", c.rho1, 2, positive=False, nonnegative=True)
        rho2 = vector("controller.rho2", c.rho2, 2, positive=False, nonnegative=True)
    else:
        raise ScenarioError(
            f"controller.rho = '{c.rho}': use 'auto', or leave it out and give "
            "rho1 and rho2"
        )
    gains = ControlGains(
        alpha,
        vector("controller.Kr", c.Kr, n),
        np.broadcast_to(Gamma, (p,)).copy(),
        kn,
        rho1,
        rho2,
    )
    designs = {
        name: make_gain_design(
            name, vector(f"controller.designs.{name}.k", d.k, n), Delta
        )
        for name, d in c.designs.items()
        if name in GAIN_DESIGNS
    }
    # An identified model needs no fallback scale (its own θ is the model).
    model_scale = s.theta_hat0_scale if identified is None else 1.0
    baseline_gains, notes = prepare_baselines(c, n, gains, model_scale, vector)
    e0 = trajectory.Eval(0.0)[0] - q0
    for i in range(n):
        if abs(e0[i]) >= Delta[i]:
            raise ScenarioError(
                f"initial_state.q[{i}] = {q0[i]}: the initial error |e_{i + 1}(0)| = "
                f"{abs(e0[i]):.6g} must be < controller.Delta[{i}] = {Delta[i]}"
            )
        barrier = [name for name, d in designs.items() if d.constrains_error]
        cap = (1.0 - BARRIER_CAP_MARGIN) * Delta[i]
        if barrier and abs(e0[i]) >= cap:
            raise ScenarioError(
                f"initial_state.q[{i}] = {q0[i]}: the initial error |e_{i + 1}(0)| = "
                f"{abs(e0[i]):.9g} is at or past the gain's cap (1 − "
                f"{BARRIER_CAP_MARGIN:g}) controller.Delta[{i}] = {cap:.9g} of "
                f"{', '.join(barrier)}, where the law holds its gain: start inside it"
            )
    prepared = PreparedScenario(
        s,
        trajectory,
        gains,
        designs,
        integrator,
        q0,
        v0,
        plant,
        rho_estimate,
        baselines=baseline_gains,
        Delta=Delta,
        sample_period=sample_period,
        notes=notes,
        faults=faults,
        true_arm=prepare_true_arm(s.faults, plant, s.duration, vector),
        theta_hat0=theta_hat0,
        identified=identified,
    )
    if reused is not None:
        prepared.share_tables(reused)
    if box is not None:
        adopt_box(prepared, s.uncertainty, box)
        initial_states(prepared, s.uncertainty)
    return prepared


def _integrator_settings(sim: SimulatorSettingsConfig) -> IntegratorSettings:
    """The simulator: section, checked (Drake's integrator names listed)."""
    schemes = integration_schemes()
    if sim.integrator not in schemes:
        raise ScenarioError(
            f"simulator.integrator = '{sim.integrator}': choose one of "
            f"{', '.join(schemes)}"
        )
    finite_number("simulator.accuracy", sim.accuracy, positive=True)
    finite_number("simulator.max_step_size", sim.max_step_size, positive=True)
    if sim.desired_regressor not in DESIRED_REGRESSORS:
        raise ScenarioError(
            f"simulator.desired_regressor = '{sim.desired_regressor}': choose one "
            f"of {', '.join(DESIRED_REGRESSORS)}"
        )
    if sim.max_steps < 1:
        raise ScenarioError(f"simulator.max_steps = {sim.max_steps}: must be >= 1")
    finite_number("simulator.max_log_megabytes", sim.max_log_megabytes, positive=True)
    return IntegratorSettings(
        scheme=sim.integrator,
        accuracy=float(sim.accuracy),
        max_step_size=float(sim.max_step_size),
        error_control=bool(sim.error_control),
        max_steps=int(sim.max_steps),
    )


def check_sweep(sweep: SweepConfig) -> None:
    """The sweep: section's values (checked by prepare, used or not)."""
    for key in ("initial_error", "true_theta_spread"):
        value = finite_number(f"sweep.{key}", getattr(sweep, key))
        if not 0.0 <= value < 1.0:
            raise ScenarioError(f"sweep.{key} = {value}: must be in [0, 1)")
    scale = sweep.theta_hat0_scale
    if scale:
        if len(scale) != 2:
            raise ScenarioError(
                f"sweep.theta_hat0_scale = {list(scale)}: give [low, high]"
            )
        low, high = (
            finite_number(f"sweep.theta_hat0_scale[{i}]", x)
            for i, x in enumerate(scale)
        )
        if not 0.0 <= low <= high:
            raise ScenarioError(
                f"sweep.theta_hat0_scale = {list(scale)}: need 0 <= low <= high"
            )


def _check_design_names(c: ControllerConfig) -> None:
    if not c.designs:
        raise ScenarioError("controller.designs is empty: list at least one design")
    known = (*GAIN_DESIGNS, *BASELINES)
    for name, d in c.designs.items():
        if name not in known:
            raise ScenarioError(
                f"controller.designs.{name}: unknown design '{name}' (choose from "
                f"{', '.join(known)})"
            )
        default = DesignConfig()
        for key in yaml_fields(DesignConfig):
            value = getattr(d, key)
            if key not in DESIGN_KEYS[name] and value != getattr(default, key):
                raise ScenarioError(
                    f"controller.designs.{name}.{key} = {value}: not a key of design "
                    f"'{name}' (its keys: {', '.join(DESIGN_KEYS[name])})"
                )


def _sample_period(c: ControllerConfig) -> float:
    period = finite_number("controller.sample_period", c.sample_period)
    if period < 0:
        raise ScenarioError(
            f"controller.sample_period = {period}: must be >= 0 (0: continuous time)"
        )
    return period
