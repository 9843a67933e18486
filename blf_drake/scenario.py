"""Scenarios: checking a loaded scenario against its arm, and running it.

:func:`prepare` checks every value of a scenario (loaded by
:mod:`blf_drake.config`) before anything runs and builds its objects;
:func:`run_design` simulates one design and :func:`report_design` gives its
JSON report. The loading API of :mod:`blf_drake.config` is importable from
here too, as the one entry point a user needs.
"""

import dataclasses
import math
import typing
from pathlib import Path

import numpy as np
from pydrake.geometry import Meshcat
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.framework import DiagramBuilder

from blf_drake import baselines, limits, sampled
from blf_drake.analysis import baseline_report, design_report, theorem_check
from blf_drake.barrier_filter import BarrierFilterGains
from blf_drake.barriers import GAIN_DESIGNS, GainDesign, make_gain_design
from blf_drake.baselines import BASELINES, ComputedTorqueGains
from blf_drake.bounds import RhoEstimate, estimate_rho
from blf_drake.config import (
    DESIGN_KEYS,
    DESIRED_REGRESSORS,
    NOMINAL_FALLBACK_SCALE,
    REGRESSORS,
    TRAJECTORY_KINDS,
    ControllerConfig,
    DesignConfig,
    FaultsConfig,
    InitialStateConfig,
    PayloadConfig,
    Scenario,
    ScenarioError,
    SimulatorSettingsConfig,
    SweepConfig,
    TrajectoryConfig,
    find_scenario,
    load_scenario,
    parse_scenario,
    shipped_scenarios,
    yaml_fields,
)
from blf_drake.control_law import ControlGains, check_vector
from blf_drake.controller import ConstrainedAdaptiveController
from blf_drake.desired_regressor import DesiredRegressorTable
from blf_drake.diagram import (
    ClosedLoop,
    ConnectClosedLoop,
    MakeArmPlant,
    MakeClosedLoop,
    MakeRegressor,
)
from blf_drake.faults import (
    Faults,
    FaultyController,
    TrueArm,
    replay_lyapunov,
    segment_index,
    true_theta_parts,
)
from blf_drake.simulation import IntegratorSettings, Simulate, SimulationResult
from blf_drake.slotine_li import SlotineLiGains, fill_slotine_li_analysis
from blf_drake.trajectories import DrakeTrajectory, SineRamp, cubic_through_knots

__all__ = [
    "ControllerConfig",
    "DesignConfig",
    "FaultsConfig",
    "InitialStateConfig",
    "PayloadConfig",
    "PreparedScenario",
    "Scenario",
    "ScenarioError",
    "SimulatorSettingsConfig",
    "SweepConfig",
    "TrajectoryConfig",
    "build_loop",
    "find_scenario",
    "load_scenario",
    "parse_scenario",
    "prepare",
    "report_design",
    "run_design",
    "shipped_scenarios",
    "simulate_design",
]


# --------------------------------------------------------------- checking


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

    #: Yd tables already built, by the duration they cover.
    _tables: dict = dataclasses.field(default_factory=dict, repr=False)

    def true_segments(self, duration: float = math.inf) -> list:
        """[(t_k, context of ``plant``)]: the true parameters from each t_k on
        (:meth:`blf_drake.faults.TrueArm.segments`). Every change by default:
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

    @property
    def design_names(self) -> list[str]:
        """Every design, gain designs and baselines, in the scenario's order."""
        return list(self.scenario.controller.designs)


def _checked(check, *args, **kwargs):
    try:
        return check(*args, **kwargs)
    except ValueError as error:
        raise ScenarioError(str(error)) from None


def _number(name: str, value: float, *, positive: bool = False) -> float:
    if not math.isfinite(value):
        raise ScenarioError(f"{name} = {value}: must be finite (no NaN or infinity)")
    if positive and value <= 0:
        raise ScenarioError(f"{name} = {value}: must be > 0")
    return float(value)


def prepare(scenario: Scenario) -> PreparedScenario:
    """Checks every value of ``scenario`` against its arm; builds its objects.

    Loads the arm model (to learn n and p) but simulates nothing.
    """
    s = scenario
    _number("duration", s.duration, positive=True)
    _number("theta_hat0_scale", s.theta_hat0_scale)
    if s.regressor not in REGRESSORS:
        raise ScenarioError(
            f"regressor = '{s.regressor}': choose one of {', '.join(REGRESSORS)}"
        )
    c = s.controller
    _check_design_names(c)
    sim = s.simulator
    _number("simulator.accuracy", sim.accuracy, positive=True)
    _number("simulator.max_step_size", sim.max_step_size, positive=True)
    if sim.desired_regressor not in DESIRED_REGRESSORS:
        raise ScenarioError(
            f"simulator.desired_regressor = '{sim.desired_regressor}': choose one "
            f"of {', '.join(DESIRED_REGRESSORS)}"
        )

    plant = _checked(MakeArmPlant, DiagramBuilder(), s.arm_source())
    n = plant.num_velocities()
    regressor = _checked(MakeRegressor, plant, s.regressor)
    p = regressor.num_parameters

    def vector(name, value, size, **kw):
        return _checked(check_vector, name, value, size, **kw)

    trajectory = _make_trajectory(s.trajectory, n, vector, s.duration, s.folder)
    q0 = vector("initial_state.q", s.initial_state.q, n, positive=False)
    v0 = vector("initial_state.v", s.initial_state.v, n, positive=False)
    _checked(limits.check_initial_position, plant, q0)
    _checked(limits.check_trajectory_limits, plant, trajectory, s.duration)
    Delta = vector("controller.Delta", c.Delta, n)
    Gamma = vector("controller.Gamma", c.Gamma, p if len(c.Gamma) != 1 else 1)
    alpha = vector("controller.alpha", c.alpha, n)
    kn = vector("controller.kn", [c.kn], 1)[0]
    rho_estimate = None
    if c.rho == "auto":
        r_max = _number("controller.rho_r_max", c.rho_r_max, positive=True)
        margin = _number("controller.rho_margin", c.rho_margin, positive=True)
        if margin < 1.0:
            raise ScenarioError(f"controller.rho_margin = {margin}: must be >= 1")
        rho_estimate = estimate_rho(
            plant,
            trajectory,
            Delta,
            alpha,
            kn,
            s.duration,
            r_max=r_max,
            margin=margin,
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
    baseline_gains, notes = _prepare_baselines(c, n, gains, s.theta_hat0_scale, vector)
    e0 = trajectory.Eval(0.0)[0] - q0
    for i in range(n):
        if abs(e0[i]) >= Delta[i]:
            raise ScenarioError(
                f"initial_state.q[{i}] = {q0[i]}: the initial error |e_{i + 1}(0)| = "
                f"{abs(e0[i]):.6g} must be < controller.Delta[{i}] = {Delta[i]}"
            )
    integrator = IntegratorSettings(
        scheme=sim.integrator,
        accuracy=sim.accuracy,
        max_step_size=sim.max_step_size,
        error_control=sim.error_control,
    )
    return PreparedScenario(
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
        sample_period=_sample_period(c),
        notes=notes,
        faults=_prepare_faults(s.faults, plant, vector),
        true_arm=_prepare_true_arm(s.faults, plant, s.duration, vector),
    )


def _prepare_faults(f: FaultsConfig, plant: MultibodyPlant, vector) -> Faults:
    for key in ("noise_q", "noise_v"):
        if _number(f"faults.{key}", getattr(f, key)) < 0:
            raise ScenarioError(f"faults.{key} = {getattr(f, key)}: must be >= 0")
    period = _number("faults.noise_period", f.noise_period, positive=True)
    if isinstance(f.torque_limit, str):
        limit = _model_torque_limit(f.torque_limit, plant)
    elif f.torque_limit:
        limit = vector("faults.torque_limit", f.torque_limit, plant.num_velocities())
    else:
        limit = ()
    return Faults(
        noise_q=float(f.noise_q),
        noise_v=float(f.noise_v),
        noise_period=period,
        noise_seed=int(f.noise_seed),
        torque_limit=tuple(float(x) for x in limit),
    )


def _model_torque_limit(value: str, plant: MultibodyPlant) -> np.ndarray:
    """``faults.torque_limit: model``: the model's effort limits, all given."""
    if value != "model":
        raise ScenarioError(
            f"faults.torque_limit = '{value}': give one limit per joint, or "
            "'model' for the model's effort limits"
        )
    effort = limits.effort_limits(plant)
    names = limits.velocity_joint_names(plant)
    missing = [names[i] for i in np.flatnonzero(~np.isfinite(effort))]
    if missing:
        raise ScenarioError(
            "faults.torque_limit = 'model': the model gives no effort limit for "
            f"joint {', '.join(repr(m) for m in missing)}; give the limits as a list"
        )
    return effort


def _prepare_true_arm(
    f: FaultsConfig, plant: MultibodyPlant, duration: float, vector
) -> TrueArm:
    """faults.true_theta_scale and faults.payload, checked against the arm."""
    scale = f.true_theta_scale
    if scale:
        parts = true_theta_parts(plant)
        if len(scale) not in (1, parts.total):
            raise ScenarioError(
                f"faults.true_theta_scale = {scale}: give 1 value or {parts.total} "
                f"({parts.describe()})"
            )
        for i, value in enumerate(scale):
            _number(f"faults.true_theta_scale[{i}]", value, positive=True)
    payload = f.payload
    mass = _number("faults.payload.mass", payload.mass)
    if mass < 0:
        raise ScenarioError(f"faults.payload.mass = {payload.mass}: must be >= 0")
    time = _number("faults.payload.time", payload.time)
    if not 0.0 <= time <= duration:
        raise ScenarioError(
            f"faults.payload.time = {payload.time}: must be in [0, duration = "
            f"{duration:g}]"
        )
    position = vector("faults.payload.position", payload.position, 3, positive=False)
    return TrueArm(
        theta_scale=tuple(float(x) for x in scale),
        payload_mass=mass,
        payload_time=time,
        payload_position=tuple(float(x) for x in position),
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
    period = _number("controller.sample_period", c.sample_period)
    if period < 0:
        raise ScenarioError(
            f"controller.sample_period = {period}: must be >= 0 (0: continuous time)"
        )
    return period


def nominal_model_scale(theta_hat0_scale: float) -> tuple[float, str]:
    """The scale of the wrong model of ``idc_nominal`` and ``cbf_qp``, and a note.

    The model is the arm with inertial parameters and damping × theta_hat0_scale
    (θ̂(0) of the adaptive designs); at scale 0 that model has no mass, so
    :data:`NOMINAL_FALLBACK_SCALE` is used instead and the note says so.
    """
    if theta_hat0_scale > 0:
        return theta_hat0_scale, ""
    if theta_hat0_scale == 0:
        return NOMINAL_FALLBACK_SCALE, (
            f"theta_hat0_scale = 0 would make a massless model: this design's "
            f"model has {NOMINAL_FALLBACK_SCALE:g} x the true inertial parameters "
            "and damping instead"
        )
    raise ScenarioError(
        f"theta_hat0_scale = {theta_hat0_scale}: idc_nominal and cbf_qp need a "
        "model scale > 0"
    )


def _prepare_baselines(
    c: ControllerConfig, n: int, gains: ControlGains, theta_hat0_scale: float, vector
) -> tuple[dict[str, typing.Any], dict[str, str]]:
    """The gains of every baseline design listed, checked; notes per design."""
    result: dict[str, typing.Any] = {}
    notes: dict[str, str] = {}
    for name, d in c.designs.items():
        if name not in BASELINES:
            continue
        where = f"controller.designs.{name}"

        def gain(key, value, size=n, where=where, **kw):
            return vector(f"{where}.{key}", value, size, **kw)

        if name == "slotine_li":
            result[name] = SlotineLiGains(
                gain("Lambda", d.Lambda), gain("K", d.K), gains.Gamma
            )
            continue
        scale = 1.0
        if name in ("idc_nominal", "cbf_qp"):
            scale, notes[name] = nominal_model_scale(theta_hat0_scale)
        kp, kd = gain("kp", d.kp), gain("kd", d.kd)
        if name == "cbf_qp":
            margin = _number(f"{where}.cbf_margin", d.cbf_margin, positive=True)
            if margin > 1.0:
                raise ScenarioError(f"{where}.cbf_margin = {margin}: must be <= 1")
            poles = gain("cbf_poles", d.cbf_poles, 2)
            result[name] = BarrierFilterGains(
                kp, kd, (float(poles[0]), float(poles[1])), margin, scale
            )
            continue
        ki = (
            np.zeros(n)
            if not d.ki
            else gain("ki", d.ki, positive=False, nonnegative=True)
        )
        result[name] = ComputedTorqueGains(kp, kd, ki, scale)
    return result, notes


def _read_knots_file(t: TrajectoryConfig, folder: str) -> TrajectoryConfig:
    """``t`` with its times and knots read from ``t.knots_file``."""
    path = Path(folder) / Path(t.knots_file).expanduser()
    if t.times or t.knots:
        raise ScenarioError(
            f"trajectory.knots_file = '{t.knots_file}': give either a knots file "
            "or times and knots, not both"
        )
    try:
        rows = np.loadtxt(path, delimiter=",", comments="#", ndmin=2)
    except (OSError, ValueError) as error:
        reason = str(error).strip().splitlines()[0]
        raise ScenarioError(
            f"trajectory.knots_file = '{t.knots_file}': cannot read {path} ({reason})"
        ) from None
    return dataclasses.replace(
        t, knots_file="", times=rows[:, 0].tolist(), knots=rows[:, 1:].tolist()
    )


def _make_trajectory(
    t: TrajectoryConfig, n: int, vector, duration: float, folder: str = "."
):
    if t.kind == "sine_ramp":
        amplitude = vector("trajectory.amplitude", t.amplitude, n, positive=False)
        frequency = vector(
            "trajectory.frequency",
            t.frequency,
            1 if len(t.frequency) == 1 else n,
            positive=False,
        )
        _number("trajectory.ramp", t.ramp, positive=True)
        offset = vector(
            "trajectory.offset",
            t.offset,
            1 if len(t.offset) == 1 else n,
            positive=False,
        )
        return SineRamp(amplitude, frequency, t.ramp, offset)
    if t.kind == "piecewise_polynomial":
        if t.knots_file:
            t = _read_knots_file(t, folder)
        times = vector("trajectory.times", t.times, None, positive=False)
        if times.size < 2 or np.any(np.diff(times) <= 0):
            raise ScenarioError(
                f"trajectory.times = {t.times}: needs two or more increasing times"
            )
        knots = np.array(
            [
                vector(f"trajectory.knots[{i}]", row, n, positive=False)
                for i, row in enumerate(t.knots)
            ]
        )
        if len(knots) != times.size:
            raise ScenarioError(
                f"trajectory.knots has {len(knots)} rows; trajectory.times has "
                f"{times.size}"
            )
        if duration > times[-1]:
            raise ScenarioError(
                f"duration = {duration}: the trajectory's last knot is at "
                f"{times[-1]:g} s; the run must end by then"
            )
        return DrakeTrajectory(cubic_through_knots(times, knots))
    raise ScenarioError(
        f"trajectory.kind = '{t.kind}': choose one of {', '.join(TRAJECTORY_KINDS)}"
    )


# ---------------------------------------------------------------- running


def build_loop(prepared: PreparedScenario, design: str, **kwargs) -> ClosedLoop:
    """The closed loop of one design of a prepared scenario."""
    if (
        design in prepared.baselines
        or prepared.sample_period > 0
        or prepared.faults.active
    ):
        return _build_other_loop(prepared, design, **kwargs)
    s = prepared.scenario
    return MakeClosedLoop(
        s.arm_source(),
        prepared.trajectory,
        prepared.designs[design],
        prepared.gains,
        regressor=s.regressor,
        theta_hat0_scale=s.theta_hat0_scale,
        **kwargs,
    )


def _build_other_loop(
    prepared: PreparedScenario,
    design: str,
    *,
    log_period: float | None = 1e-3,
    meshcat=None,
    desired_regressor=None,
) -> ClosedLoop:
    """A baseline's loop, or any design's with a sampled controller or faults.

    ``desired_regressor`` (t ↦ Yd(t)) is for the paper's designs only.
    """
    s = prepared.scenario
    builder = DiagramBuilder()
    plant = MakeArmPlant(builder, s.arm_source())
    regressor = MakeRegressor(plant, s.regressor)
    theta_hat0 = s.theta_hat0_scale * regressor.parameters(plant.CreateDefaultContext())
    controller = _make_controller(
        prepared, design, plant, regressor, theta_hat0, desired_regressor
    )
    if prepared.faults.active:
        controller = FaultyController(controller, prepared.faults)
    gain_design = prepared.designs.get(design)
    return ConnectClosedLoop(
        builder,
        plant,
        controller,
        prepared.trajectory,
        log_period=log_period,
        log_analysis=gain_design is not None,
        name=design,
        Delta=prepared.Delta,
        stop_at_barrier=gain_design is not None and gain_design.constrains_error,
        meshcat=meshcat,
    )


def _make_controller(
    prepared: PreparedScenario,
    design: str,
    plant,
    regressor,
    theta_hat0,
    desired_regressor=None,
):
    """The controller of ``design``, sampled if the scenario says so."""
    period = prepared.sample_period
    if design in prepared.designs:
        args = (plant, regressor, prepared.designs[design], prepared.gains, theta_hat0)
        table = {"desired_regressor": desired_regressor}
        if period > 0:
            return sampled.SampledConstrainedAdaptiveController(*args, period, **table)
        return ConstrainedAdaptiveController(*args, **table)
    if desired_regressor is not None:
        raise ValueError(f"design '{design}': desired_regressor is for log, tan, const")
    gains = prepared.baselines[design]
    if design == "slotine_li" and period > 0:
        return sampled.SampledSlotineLiController(
            plant, regressor, gains, theta_hat0, period
        )
    controller = baselines.MakeBaselineController(
        design, plant, regressor, gains, Delta=prepared.Delta, theta_hat0=theta_hat0
    )
    return (
        sampled.SampledTorqueController(controller, period)
        if period > 0
        else controller
    )


def _report_baseline(prepared: PreparedScenario, result: SimulationResult) -> dict:
    report = baseline_report(result)
    notes = (
        prepared.notes.get(result.design, ""),
        _sampling_note(prepared, False),
        _faults_note(prepared, result.V is not None),
        _true_arm_note(prepared, result, result.V is not None),
    )
    report["message"] = "; ".join(m for m in (report["message"], *notes) if m)
    return report


def _sampling_note(prepared: PreparedScenario, theorem: bool) -> str:
    if prepared.sample_period <= 0:
        return ""
    note = f"controller sampled every {prepared.sample_period:g} s (zero-order hold)"
    if theorem:
        note += ": the theorem is for the continuous-time law and does not cover it"
    return note


def _faults_note(prepared: PreparedScenario, lyapunov: bool = True) -> str:
    f = prepared.faults
    if not f.active:
        return ""
    parts = []
    if f.torque_limit:
        parts.append(f"torque limits {list(f.torque_limit)} N·m")
    if f.noisy:
        parts.append(
            f"measurement noise σ_q = {f.noise_q:g}, σ_v = {f.noise_v:g} "
            f"(seed {f.noise_seed})"
        )
    note = "faults: " + ", ".join(parts)
    if lyapunov:
        note += "; V and V̇ along the true state with the applied τ"
    return note


def _true_arm_note(
    prepared: PreparedScenario, result: SimulationResult, lyapunov: bool = True
) -> str:
    arm = prepared.true_arm
    if arm.nominal:
        return ""
    parts = []
    if arm.theta_scale:
        parts.append(f"parameters x {list(arm.theta_scale)}")
    if arm.payload_mass > 0:
        parts.append(
            f"payload {arm.payload_mass:g} kg at {list(arm.payload_position)} on the "
            f"last link from t = {arm.payload_time:g} s"
        )
    note = "true arm: " + ", ".join(parts)
    if lyapunov:
        note += "; V, V̇, θ̃ and χ of the true arm"
    for change in result.plant_changes:
        if change["V_before"] is not None and lyapunov:
            note += (
                f"; V jumps from {change['V_before']:.6g} to "
                f"{change['V_after']:.6g} at t = {change['time']:g} s, so the "
                "certified bound from V(0) covers the run only up to then"
            )
    return note


def report_design(prepared: PreparedScenario, result: SimulationResult) -> dict:
    """The JSON report of one run: metrics, and the theorem checked on it.

    Where the theorem's conditions did not hold on the run, the message says
    so plainly: V̇ ≤ 0 and the certified bound are then not guaranteed.
    A baseline's report has the same keys, with ``certified_e_bound`` and
    ``gain_condition_holds`` None (no such certificate). Every report has
    ``peak_tau_over_effort_limit``: max |τ_i| over the model's effort limit
    of joint i (None where the model gives none).
    """
    if result.design in prepared.baselines:
        report = _report_baseline(prepared, result)
    else:
        report = _report_gain_design(prepared, result)
    report["peak_tau_over_effort_limit"] = (
        [None] * len(report["max_abs_tau"])
        if prepared.plant is None
        else limits.peak_over_effort_limit(prepared.plant, report["max_abs_tau"])
    )
    exceeded = [
        i + 1
        for i, x in enumerate(report["peak_tau_over_effort_limit"])
        if x is not None and x > 1.0
    ]
    if exceeded:
        note = f"peak torque exceeds the model's effort limit on joint {exceeded}"
        report["message"] = "; ".join(m for m in (report["message"], note) if m)
    return report


def _report_gain_design(prepared: PreparedScenario, result: SimulationResult) -> dict:
    report = design_report(result, prepared.designs[result.design], prepared.gains)
    notes = (
        _sampling_note(prepared, True),
        _faults_note(prepared),
        _true_arm_note(prepared, result),
    )
    report["message"] = "; ".join(m for m in (report["message"], *notes) if m)
    if result.Vdot is None or prepared.plant is None:
        return report
    # χ of the arm simulated: the true parameters in force at each sample.
    segments = [] if prepared.true_arm.nominal else prepared.true_segments()
    check = theorem_check(
        result, prepared.plant, prepared.trajectory, prepared.gains, segments
    )
    report.update(check)
    problems = []
    if not check["chi_bound_holds"]:
        problems.append(
            f"|chi| exceeded rho1 |e| + rho2 |r| (worst ratio "
            f"{check['worst_chi_ratio']:.3g})"
        )
    if check["beta_min"] <= 0.0:
        problems.append(f"beta fell to {check['beta_min']:.3g} <= 0")
    if problems:
        note = "theorem conditions not met on this run: " + "; ".join(problems)
        note += ", so V̇ <= 0 and the certified bound are not guaranteed"
        report["message"] = "; ".join(m for m in (report["message"], note) if m)
    return report


def run_design(
    prepared: PreparedScenario,
    design: str,
    duration: float | None = None,
    *,
    meshcat: Meshcat | None = None,
) -> SimulationResult:
    """Simulates one design of the scenario (``duration`` overrides the file's).

    With ``meshcat`` the arm is drawn there as it moves (e.g. to record it).
    """
    return simulate_design(prepared, design, duration, meshcat=meshcat)[1]


def simulate_design(
    prepared: PreparedScenario,
    design: str,
    duration: float | None = None,
    *,
    meshcat: Meshcat | None = None,
) -> tuple[ClosedLoop, SimulationResult]:
    """As :func:`run_design`, returning the closed loop too (to look inside)."""
    s = prepared.scenario
    duration = s.duration if duration is None else duration
    # The table serves the paper's designs; the baselines have their own laws.
    table = prepared.desired_regressor(duration) if design in prepared.designs else None
    loop = build_loop(prepared, design, desired_regressor=table, meshcat=meshcat)
    result = Simulate(
        loop,
        duration,
        prepared.q0,
        prepared.v0,
        prepared.integrator,
        plant_changes=prepared.true_arm.changes(),
    )
    complete_analysis(prepared, loop, result)
    return loop, result


def complete_analysis(
    prepared: PreparedScenario, loop: ClosedLoop, result: SimulationResult
) -> None:
    """Fills in V and V̇ of a run where the loop's loggers could not.

    Slotine–Li's analysis ports are not logged by ConnectClosedLoop, and
    under faults the paper controller's own V̇ is at its measured state: V
    and V̇ are then evaluated from the logs, along the true state with the
    applied τ (:func:`blf_drake.slotine_li.fill_slotine_li_analysis`,
    :func:`faults.replay_lyapunov`).
    """
    if not loop.loggers:
        return
    if result.design == "slotine_li":
        replay, controller = fill_slotine_li_analysis, loop.controller
    elif result.design in prepared.designs and prepared.faults.active:
        replay, controller = replay_lyapunov, loop.controller.controller
    else:
        return
    if not result.plant_changes:  # one true arm over the run: the controller's
        replay(controller, result, prepared.trajectory)
        return
    # The arm changed during the run: replay each segment with the true
    # parameters in force there (the sample at a change is the one before).
    segments = prepared.true_segments()
    index = segment_index(result.t, segments)
    pieces = []
    for k, (_, context) in enumerate(segments):
        rows = np.flatnonzero(index == k)
        if rows.size == 0:
            continue
        piece = dataclasses.replace(
            result,
            **{
                name: getattr(result, name)[rows]
                for name in ("t", "q", "v", "qd", "qd_dot", "tau", "theta_hat")
            },
            **{name: None for name in ("V", "Vdot")},
        )
        if replay is fill_slotine_li_analysis:
            piece.e = piece.r = None
        controller.SetTrueParameters(context)
        replay(controller, piece, prepared.trajectory)
        pieces.append(piece)
    for name in ("e", "r", "V", "Vdot"):
        if getattr(pieces[0], name) is not None:
            setattr(result, name, np.concatenate([getattr(p, name) for p in pieces]))
    controller.SetTrueParameters(segments[-1][1])
