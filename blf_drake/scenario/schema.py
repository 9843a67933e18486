"""The scenario schema (a contract): the dataclasses a scenario file is
loaded into with Drake's ``yaml_load_typed``, and the names they use."""

# No `from __future__ import annotations` here: Drake's yaml_load_typed reads
# dataclass field types, which must stay real types, not strings.

import dataclasses

from pydrake.common.yaml import yaml_dump_typed, yaml_load_typed
from pydrake.multibody.parsing import ModelDirective, ModelDirectives

from blf_drake.law.barriers import GAIN_DESIGNS
from blf_drake.model.arms import ArmSource
from blf_drake.systems.integrators import DEFAULT_MAX_STEPS

REGRESSORS = ("paper", "automatic", "automatic_base")


DESIRED_REGRESSORS = ("table", "online")


TRAJECTORY_KINDS = ("sine_ramp", "piecewise_polynomial", "excitation")


#: Trajectory keys that take one number for all joints as well as a list.
SCALAR_OR_LIST = ("frequency", "offset")


#: The keys of one Drake ModelDirective (each entry has exactly one), and
#: their types.
DIRECTIVE_KEYS = {f.name: f.type for f in ModelDirective.__fields__}


#: The default memory budget of one run (``simulator.max_log_megabytes``).
DEFAULT_MAX_LOG_MEGABYTES = 2000.0


class ScenarioError(ValueError):
    """A scenario that cannot run, with the field and value at fault."""


@dataclasses.dataclass
class TrajectoryConfig:
    """``sine_ramp``: qd_i = o_i + a_i sin(w_i t)(1 − exp(−b t³)), w in
    rad/s (one value or one per joint), b = ``ramp`` in 1/s³, o =
    ``offset`` the pose it moves about (one value or one per joint; 0).
    ``piecewise_polynomial``: a C² cubic through ``knots`` (one row of n
    positions per entry of ``times``) with zero end velocities, or through
    the rows ``t, q_1, …, q_n`` of the CSV file ``knots_file`` (a path
    relative to the scenario file; ``#`` starts a comment). qd'' is then
    continuous, as the desired regressor in τ needs; the run must end by
    the last knot.
    ``excitation``: for identification, a finite Fourier series per joint
    (Swevers et al. 1997), qd_i = q0_i + Σ_{l≤L} (a_il sin(l ω t) − b_il
    cos(l ω t)) / (l ω), ω = 2π/``period`` [s], L = ``harmonics``, exactly
    periodic; it starts at rest at initial_state.q (``offset``, if given,
    must be that pose), with Σ_l a_il = 0 and Σ_l l b_il = 0; a sweep's
    draws keep the file's. Its coefficients are designed (seeded by
    ``excitation_seed``, kept in-process by arm and settings) for a small
    condition number of the base regressor stacked over one period, its
    columns scaled to unit norm, with q inside the model's position limits
    less ``position_margin`` [rad or m] and |qd'| within ``speed_fraction``
    of its velocity limits (a joint without limits: the start ± π rad and
    2 rad/s). Or given: ``coefficients``, one row [a_i1..a_iL, b_i1..b_iL]
    per joint, as a design's ``trajectory.coefficients`` (then no design
    key). See :mod:`blf_drake.model.excitation_design`."""

    kind: str = "sine_ramp"
    amplitude: list[float] = dataclasses.field(default_factory=list)
    frequency: list[float] = dataclasses.field(default_factory=lambda: [1.0])
    ramp: float = 0.3
    offset: list[float] = dataclasses.field(default_factory=lambda: [0.0])
    times: list[float] = dataclasses.field(default_factory=list)
    knots: list[list[float]] = dataclasses.field(default_factory=list)
    knots_file: str = ""
    period: float = 10.0
    harmonics: int = 5
    speed_fraction: float = 0.5
    position_margin: float = 0.1
    excitation_seed: int = 0
    coefficients: list[list[float]] = dataclasses.field(default_factory=list)


@dataclasses.dataclass
class InitialStateConfig:
    q: list[float] = dataclasses.field(default_factory=list)
    v: list[float] = dataclasses.field(default_factory=list)


@dataclasses.dataclass
class DesignConfig:
    """The gains of one design; which keys apply depends on the design.

    ``log``, ``tan``, ``const``: ``k``. ``idc_exact``, ``idc_nominal``
    (computed torque): ``kp``, ``kd`` and optionally ``ki``. ``slotine_li``:
    ``Lambda``, ``K`` (its Γ is ``controller.Gamma``). ``cbf_qp``: ``kp``,
    ``kd`` of its nominal law, ``cbf_poles`` [p1, p2] > 0 and ``cbf_margin``
    in (0, 1]. See :mod:`blf_drake.systems.baselines`.
    """

    k: list[float] = dataclasses.field(default_factory=list)
    kp: list[float] = dataclasses.field(default_factory=list)
    kd: list[float] = dataclasses.field(default_factory=list)
    ki: list[float] = dataclasses.field(default_factory=list)
    Lambda: list[float] = dataclasses.field(default_factory=list)
    K: list[float] = dataclasses.field(default_factory=list)
    cbf_poles: list[float] = dataclasses.field(default_factory=list)
    cbf_margin: float = 1.0


#: The keys of DesignConfig each design uses (others must keep their default).
DESIGN_KEYS = {
    **{name: ("k",) for name in GAIN_DESIGNS},
    "idc_exact": ("kp", "kd", "ki"),
    "idc_nominal": ("kp", "kd", "ki"),
    "slotine_li": ("Lambda", "K"),
    "cbf_qp": ("kp", "kd", "cbf_poles", "cbf_margin"),
}


#: The model scale of ``idc_nominal`` and ``cbf_qp`` where theta_hat0_scale is 0.
NOMINAL_FALLBACK_SCALE = 0.5


@dataclasses.dataclass
class ControllerConfig:
    """Gains of the law; ``Gamma`` has p entries, or one for all."""

    alpha: list[float] = dataclasses.field(default_factory=list)
    Kr: list[float] = dataclasses.field(default_factory=list)
    Delta: list[float] = dataclasses.field(default_factory=list)
    Gamma: list[float] = dataclasses.field(default_factory=list)
    kn: float = 1.0
    rho1: list[float] = dataclasses.field(default_factory=lambda: [0.0, 0.0])
    rho2: list[float] = dataclasses.field(default_factory=lambda: [0.0, 0.0])
    designs: dict[str, DesignConfig] = dataclasses.field(default_factory=dict)
    #: 'auto': estimate constant ρ1, ρ2 from the model (rho1, rho2 ignored)
    #: over |e_i| < Δ_i and ‖r‖ ≤ rho_r_max, scaled by rho_margin.
    rho: str = ""
    rho_r_max: float = 1.0
    rho_margin: float = 1.5
    #: Seconds between samples of a digital controller (τ held in between,
    #: θ̂ updated at the samples); 0: the continuous-time law.
    sample_period: float = 0.0


@dataclasses.dataclass
class SimulatorSettingsConfig:
    """Optional; defaults are error-controlled RK3 at accuracy 1e-6.

    ``integrator``: a name of Drake's ``SimulatorConfig.integration_scheme``.
    With error control, ``accuracy`` must be ≤ 1e-3 × the smallest Δ_i
    (:data:`blf_drake.scenario.budgets.ACCURACY_PER_DELTA`). A fixed step
    (``error_control: false``, or a scheme without error control) is
    ``max_step_size``, and the run is logged at a multiple of it.

    The budgets of one run: ``max_steps`` steps (a run that takes more ends
    with status ``failed``) and ``max_log_megabytes`` of logs and
    desired-regressor table. A scenario that would need more (a fixed step,
    a noise or controller sample period, or a log period too short for its
    duration; a log too large) is refused before it runs.
    """

    integrator: str = "runge_kutta3"
    accuracy: float = 1e-6
    max_step_size: float = 1e-3
    error_control: bool = True
    #: 'table': Yd precomputed along the desired trajectory (cubic Hermite on
    #: a 1 ms grid, ~1e-12 relative); 'online': Yd computed at every step.
    desired_regressor: str = "table"
    max_steps: int = DEFAULT_MAX_STEPS
    max_log_megabytes: float = DEFAULT_MAX_LOG_MEGABYTES


@dataclasses.dataclass
class PayloadConfig:
    """A point mass ``mass`` [kg] fixed to ``body`` (a moving body's name;
    default: the last moving body) at ``time`` [s], at ``position`` [m] in
    that body's frame (mass 0: no payload)."""

    mass: float = 0.0
    time: float = 0.0
    position: list[float] = dataclasses.field(default_factory=lambda: [0.0, 0.0, 0.0])
    body: str = ""


@dataclasses.dataclass
class FaultsConfig:
    """Optional; the defaults are no fault. See :mod:`blf_drake.systems.faults` and
    :mod:`blf_drake.model.true_arm`.

    ``torque_limit``: |τ_i| ≤ limit_i (one per joint; empty: none; the
    string ``model``: the model's effort limits).
    ``noise_q``, ``noise_v``: standard deviations of Gaussian noise on the
    measured q [rad] and v [rad/s], a new sample every ``noise_period`` s,
    drawn from stream ``noise_seed`` (an integer ≥ 0).

    The true arm may differ from the nominal one the controller starts from
    (θ̂(0) = theta_hat0_scale × nominal θ; its analysis uses the true arm):
    ``true_theta_scale``: empty, the nominal arm; one value s > 0, every
    moving body's mass and rotational inertia, every joint's damping and
    every actuator's rotor inertia × s (centres of mass and gear ratios
    kept, so θ = s θ_nominal); or one value per moving body (in the plant's
    body order), then one per joint with a velocity (its damping), then one
    per actuator with a reflected inertia (its rotor inertia; an arm without
    drives has none). ``true_damping``: each joint's viscous damping itself
    (one per joint with a velocity, ≥ 0), set after the scaling (empty: as
    scaled). ``payload``: see :class:`PayloadConfig`, applied after the
    scaling.
    """

    torque_limit: list[float] | str = dataclasses.field(default_factory=list)
    noise_q: float = 0.0
    noise_v: float = 0.0
    noise_period: float = 1e-3
    noise_seed: int = 0
    true_theta_scale: list[float] = dataclasses.field(default_factory=list)
    true_damping: list[float] = dataclasses.field(default_factory=list)
    payload: PayloadConfig = dataclasses.field(default_factory=PayloadConfig)


@dataclasses.dataclass
class SweepConfig:
    """Optional: what each run of a Monte Carlo sweep draws (uniformly).

    ``initial_error``: e_i(0) drawn in ±initial_error · Δ_i (a fraction, in
    [0, 1); default 0.9; 0: the file's initial state). ``theta_hat0_scale``:
    [low, high], 0 ≤ low ≤ high, for θ̂(0) = scale θ (empty: the file's).
    Every field is checked by ``prepare``, used or not. With noise, every
    run draws its own noise stream. ``true_theta_spread``: every moving
    body's mass and rotational inertia, every joint's damping and every
    rotor inertia (of the actuators that have one) are scaled by its own
    draw in [1 − spread, 1 + spread] (in [0, 1); default 0.5,
    ±50 %; 0: the file's ``faults.true_theta_scale``), recorded as the run's
    ``true_theta_scale``. With an ``uncertainty:`` section the runs draw
    from that set instead (:mod:`blf_drake.sweep.set_draws`), each range
    uniformly, or with ``vertices`` at one of its ends. See
    :mod:`blf_drake.sweep.monte_carlo`.
    """

    initial_error: float = 0.9
    theta_hat0_scale: list[float] = dataclasses.field(default_factory=list)
    true_theta_spread: float = 0.5
    vertices: bool = False


#: The robots the hardware path drives (``hardware.robot``, ``--robot``).
ROBOTS = ("iiwa", "panda")


#: Who compensates gravity on the robot (``hardware.gravity``).
GRAVITY_POLICIES = ("robot", "none")


@dataclasses.dataclass
class HardwareConfig:
    """Optional: how the law meets a real robot (:mod:`blf_drake.hardware`);
    the defaults change nothing else a scenario does.

    ``robot``: ``iiwa`` or ``panda`` (empty: the one ``--robot`` names).
    ``gravity``: ``robot``, the robot adds its own gravity compensation (the
    iiwa and the Panda always do), computed on the model ``robot_model``, so
    the law sends τ − G_robot(q); ``none``: the robot adds nothing and the
    law sends τ. ``robot_model``: the model file the robot's gravity is
    computed on (relative to the scenario file; empty: the scenario's arm
    with its nominal parameters).
    """

    robot: str = ""
    gravity: str = "robot"
    robot_model: str = ""


@dataclasses.dataclass
class PayloadRangeConfig:
    """A point mass the arm may carry, anywhere in a box: ``mass`` [low,
    high] kg, at a point P whose position p_BoP_B [m] (in the frame of
    ``body``, from its origin Bo, as Drake's body frames are) lies in the box
    ``position`` [[x, y, z] low, [x, y, z] high]. ``body``: a moving body's
    name (default: the last moving body, where ``faults.payload`` goes).
    Empty ``mass``: no payload."""

    body: str = ""
    mass: list[float] = dataclasses.field(default_factory=list)
    position: list[list[float]] = dataclasses.field(default_factory=list)


@dataclasses.dataclass
class UncertaintyConfig:
    """Optional: the arms and initial states a certificate must hold for
    (:mod:`blf_drake.analysis.certificate`).

    ``bodies``: every moving body's spatial inertia may be s_b × the
    nominal one, s_b in [1 − bodies, 1 + bodies] (a fraction in [0, 1));
    or, written as a mapping {body name: fraction}, per body (the bodies not
    named are exact; read into ``body_fractions``). ``rotor_inertia``: each
    reflected rotor inertia within ± that fraction. ``damping``: [low,
    high], each joint's viscous damping anywhere in it [N·m·s/rad or N·s/m]
    (empty: the model's). ``payload``: :class:`PayloadRangeConfig`.
    ``initial_error``: |e_i(0)| ≤ initial_error · Δ_i (a fraction in
    [0, 1); 0: the file's own initial position). ``initial_velocity_error``:
    |v_i(0) − the file's v_i(0)| ≤ this [rad/s or m/s]. ``identified``:
    see the field.
    """

    bodies: float = 0.0
    body_fractions: dict[str, float] = dataclasses.field(default_factory=dict)
    rotor_inertia: float = 0.0
    damping: list[float] = dataclasses.field(default_factory=list)
    payload: PayloadRangeConfig = dataclasses.field(
        default_factory=PayloadRangeConfig
    )
    initial_error: float = 0.0
    initial_velocity_error: float = 0.0
    #: An identification file (relative to the scenario file): θ̂(0) is its
    #: estimate (as ``theta_hat0``), and the parameter term of V(0) is
    #: bounded over its ellipsoid too (at its confidence), the smaller bound
    #: kept. Needs ``regressor: automatic_base``.
    identified: str = ""


@dataclasses.dataclass
class Scenario:
    """A scenario file. The arm is either ``arm`` (a shipped model name or a
    model file, relative to the scenario file) or ``directives`` (Drake
    ``ModelDirective`` entries, as in Drake's scenario files), with an
    optional ``package_map`` {package name: folder relative to the scenario
    file}; see :class:`blf_drake.model.arms.ArmSource`."""

    arm: str = ""
    directives: list[ModelDirective] = dataclasses.field(default_factory=list)
    package_map: dict[str, str] = dataclasses.field(default_factory=dict)
    regressor: str = "paper"
    duration: float = 10.0
    trajectory: TrajectoryConfig = dataclasses.field(default_factory=TrajectoryConfig)
    initial_state: InitialStateConfig = dataclasses.field(
        default_factory=InitialStateConfig
    )
    theta_hat0_scale: float = 0.0
    #: An identification file (``python -m blf_drake identify --write``,
    #: relative to the scenario file) that θ̂(0) starts from: its
    #: physically consistent θ read by the scenario's regressor, and the
    #: model of the idc_nominal and cbf_qp baselines. Empty:
    #: theta_hat0_scale × the nominal θ. Not with theta_hat0_scale ≠ 0.
    theta_hat0: str = ""
    controller: ControllerConfig = dataclasses.field(default_factory=ControllerConfig)
    simulator: SimulatorSettingsConfig = dataclasses.field(
        default_factory=SimulatorSettingsConfig
    )
    faults: FaultsConfig = dataclasses.field(default_factory=FaultsConfig)
    sweep: SweepConfig = dataclasses.field(default_factory=SweepConfig)
    hardware: HardwareConfig = dataclasses.field(default_factory=HardwareConfig)
    #: The set a certificate holds for (None: no ``uncertainty:`` section).
    uncertainty: UncertaintyConfig | None = None
    #: Where the scenario came from (not YAML keys): its name, and the
    #: folder that relative paths in it start from.
    name: str = dataclasses.field(default="", metadata={"yaml": False})
    folder: str = dataclasses.field(default=".", metadata={"yaml": False})

    def arm_source(self) -> ArmSource:
        """Where the arm comes from, relative paths starting at the file's folder."""
        return ArmSource(self.arm, self.directives, self.package_map, self.folder)

    # Drake's ModelDirective does not pickle (a sweep sends scenarios to
    # worker processes): the directives travel as their YAML.
    def __getstate__(self) -> dict:
        state = dict(self.__dict__)
        state["directives"] = yaml_dump_typed(
            ModelDirectives(directives=self.directives)
        )
        return state

    def __setstate__(self, state: dict) -> None:
        state = dict(state)
        state["directives"] = yaml_load_typed(
            schema=ModelDirectives, data=state["directives"]
        ).directives
        self.__dict__.update(state)
